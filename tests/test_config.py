import pytest

from lutgen import ConfigError, load_config, parse_config

GOOD = {
    "params": {"z_c": 1.0, "W1": [1.0, 1.0]},
    "grid": {"x": {"min": -0.5, "max": 0.5, "num": 11},
             "xdot": {"min": -2.0, "max": 2.0, "num": 21}},
    "store": {"chunks": [8, 8]},
}


def _with(path, value):
    import copy

    d = copy.deepcopy(GOOD)
    node = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[k]
    if value is KeyError:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return d


def test_paper_config_is_the_papers_setup():
    cfg = load_config("tables/paper.toml")
    assert cfg.shape[0] >= 201 and cfg.shape[1] >= 401
    from lutgen import LipParams

    assert cfg.params == LipParams()


def test_good_config_and_hash_is_stable():
    a, b = parse_config(GOOD), parse_config(_with("store.chunks", [4, 4]))
    assert a.table_hash() == b.table_hash()
    assert a.config_hash() != b.config_hash()
    assert parse_config(a.to_dict()) == a


@pytest.mark.parametrize(
    "path, value, key",
    [
        ("params.z_c", -1.0, "params.z_c"),
        ("params.z_c", "tall", "params.z_c"),
        ("params.T_min", 3.0, "params.T_min"),
        ("params.zc", 1.0, "params.zc: unknown key"),
        ("params.W1", [1.0], "params.W1"),
        ("params.W2", [0.0, 0.0], "params.W2"),
        ("params.Q", [1.0, "a"], "params.Q"),
        ("grid.x.min", 1.0, "grid.x.min: must be < grid.x.max"),
        ("grid.x.num", 1, "grid.x.num: must be >= 2"),
        ("grid.x.num", 2.5, "grid.x.num: must be an integer"),
        ("grid.x.num", True, "grid.x.num: must be an integer"),
        ("grid.xdot.max", float("nan"), "grid.xdot.max: must be finite"),
        ("grid.xdot.step", 0.1, "grid.xdot.step: unknown key"),
        ("grid.xdot.num", KeyError, "grid.xdot.num: missing"),
        ("grid.x", KeyError, "grid.x: missing"),
        ("grid.y", {"min": 0, "max": 1, "num": 2}, "grid.y: unknown key"),
        ("store.chunks", [0, 8], "store.chunks: must be >= 1"),
        ("store.chunks", [8], "store.chunks: must be a list of 2"),
        ("store.compressor", "zstd", "store.compressor: unknown key"),
        ("extra", {}, "extra: unknown key"),
    ],
)
def test_bad_config_names_the_key(path, value, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        parse_config(_with(path, value))


def test_not_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[params\nz_c = ")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(p)
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config(tmp_path / "missing.toml")
