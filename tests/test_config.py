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
        ("grid.z", {"min": 0, "max": 1, "num": 2}, "grid.z: unknown key"),
        ("grid.y", {"min": 0, "max": 1, "num": 2}, r"grid.ydot: missing; a 3-D table needs both"),
        ("grid.ydot", {"min": 0, "max": 1, "num": 2}, r"grid.y: missing; a 3-D table"),
        ("params.w_d", 0.2, "params.w_d: a lateral parameter, only for a 3-D table"),
        ("params.W1y", [1.0, 1.0], "params.W1y: a lateral parameter"),
        ("params.mu", 0.0, "params.mu"),
        ("params.mu", "ice", "params.mu"),
        ("grid.mu", {"min": 0.1, "max": 1, "num": 4}, r"params.mu: must lie on the mu axis "
         r"\[0.1, 1.0\] \(it is the mu of a query that gives none\), got inf"),
        ("grid.mu", {"min": 0.0, "max": 1, "num": 4}, r"grid.mu.min: must be > 0"),
        ("grid.mu", {"min": -0.5, "max": 1, "num": 4}, r"grid.mu.min: must be > 0"),
        ("grid.mu", {"min": 0.5, "max": 0.2, "num": 4}, r"grid.mu.min: must be < grid.mu.max"),
        ("grid.mu", "0.1-1", "grid.mu: must be a table"),
        ("store.chunks", [0, 8], "store.chunks: must be >= 1"),
        ("store.chunks", [8], "store.chunks: must be a list of 2"),
        ("store.compressor", "zstd", "store.compressor: unknown key"),
        ("extra", {}, "extra: unknown key"),
    ],
)
def test_bad_config_names_the_key(path, value, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.") if "(" not in key else key):
        parse_config(_with(path, value))


def test_not_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[params\nz_c = ")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(p)
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config(tmp_path / "missing.toml")


GOOD_3D = {
    "params": {"w_d": 0.25, "Ly_max": 0.35, "W1y": [2.0, 1.0]},
    "grid": {"x": {"min": -0.4, "max": 0.4, "num": 5}, "xdot": {"min": -1, "max": 1, "num": 5},
             "y": {"min": -0.2, "max": 0.4, "num": 4}, "ydot": {"min": -1, "max": 1, "num": 3},
             "t_elapsed": {"min": 0.0, "max": 0.6, "num": 2}},
}


def test_a_grid_with_y_and_ydot_is_a_3d_table_with_lateral_params():
    from lutgen import LipParams3D

    cfg = parse_config(GOOD_3D)
    assert cfg.is_3d and cfg.state_dims == 4
    assert cfg.axis_names == ("x", "xdot", "y", "ydot", "t_elapsed")
    assert cfg.fields == ("T_s0", "T_s1", "p_x", "p_y")
    assert isinstance(cfg.params, LipParams3D) and cfg.params.w_d == 0.25
    assert cfg.chunks == (12, 12, 12, 12, 2)  # state axes 12, the phase axis whole
    assert parse_config(cfg.to_dict()) == cfg


@pytest.mark.parametrize(
    "section, key, value, message",
    [
        ("params", "w_d", -0.1, "params.w_d: w_d must be >= 0"),
        ("params", "Ly_min", 0.5, "params.Ly_min: Ly_min must be < Ly_max"),
        ("params", "W2y", [0.0, 0.0], "params.W2y"),
        ("params", "Qy", [1.0], "params.Qy: must be a list of 2"),
        ("params", "wd", 0.2, "params.wd: unknown key"),
        ("store", "chunks", [4, 4], "store.chunks: must be a list of 5 integers"),
    ],
)
def test_bad_3d_config_names_the_key(section, key, value, message):
    import copy

    data = copy.deepcopy(GOOD_3D)
    data.setdefault(section, {})[key] = value
    with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
        parse_config(data)


def _flat_3d():
    import copy

    data = copy.deepcopy(GOOD_3D)
    del data["grid"]["t_elapsed"]
    return data


def test_a_3d_table_on_the_state_axes_has_a_touchdown_table():
    from lutgen.table._schema import TOUCHDOWN_NUM

    cfg = parse_config(_flat_3d())
    assert cfg.touchdown == TOUCHDOWN_NUM
    assert cfg.to_dict()["touchdown"] == {"num": list(TOUCHDOWN_NUM)}
    data = _flat_3d()
    data["touchdown"] = {"num": [51, 41]}
    cfg = parse_config(data)
    assert cfg.touchdown == (51, 41) and parse_config(cfg.to_dict()) == cfg
    # its size is part of what the values are made of
    assert cfg.table_hash() != parse_config(_flat_3d()).table_hash()
    # 2-D tables and phase tables have none, and their dicts (so hashes) say nothing
    assert parse_config(GOOD_3D).touchdown is None
    assert "touchdown" not in parse_config(GOOD_3D).to_dict()


@pytest.mark.parametrize(
    "value, message",
    [
        ({"num": [51]}, "touchdown.num: must be a list of 2 integers"),
        ({"num": 51}, "touchdown.num: must be a list of 2 integers"),
        ({"num": [51, 2]}, "touchdown.num: must be >= 3"),
        ({"num": [51, 1.5]}, "touchdown.num: must be an integer"),
        ({"num": [51, True]}, "touchdown.num: must be an integer"),
        ({"num": [5001, 51]}, "touchdown.num: must be <= 4001"),
        ({"nums": [51, 51]}, "touchdown.nums: unknown key"),
        ("51", "touchdown: must be a table"),
    ],
)
def test_bad_touchdown_config_names_the_key(value, message):
    data = _flat_3d()
    data["touchdown"] = value
    with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
        parse_config(data)


@pytest.mark.parametrize("which", ["2-D", "phase"])
def test_touchdown_only_on_a_3d_table_without_a_phase_axis(which):
    import copy

    if which == "phase":
        data = copy.deepcopy(GOOD_3D)
    else:
        data = {"grid": {"x": {"min": -0.4, "max": 0.4, "num": 5},
                         "xdot": {"min": -1, "max": 1, "num": 5}}}
    data["touchdown"] = {"num": [51, 51]}
    with pytest.raises(ConfigError, match="touchdown: only a 3-D table without a t_elapsed"):
        parse_config(data)
