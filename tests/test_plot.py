from lutgen.cli import main as lutgen_main
from lutserve.cli import main as lutserve_main


def test_lutgen_plot_writes_the_maps(paper_small_table, tmp_path, capsys):
    out = tmp_path / "maps"
    assert lutgen_main(["plot", str(paper_small_table), "--out", str(out)]) == 0
    for name in ("T_s0", "T_s1", "p", "cost_holistic", "cost_sequential", "cost_difference",
                 "live"):
        f = out / f"map_{name}.png"
        assert f.stat().st_size > 10_000, f
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_lutgen_plot_refuses_what_is_not_a_table(tmp_path, capsys):
    assert lutgen_main(["plot", str(tmp_path / "none"), "--out", str(tmp_path / "m")]) == 1
    assert "no such table" in capsys.readouterr().err


def test_evaluate_command(paper_small_table, tmp_path, capsys):
    assert lutserve_main(["evaluate", str(paper_small_table), "--samples", "400", "--map",
                          str(tmp_path / "live.png")]) == 0
    out = capsys.readouterr().out
    assert "holistic-live" in out and "plain interp." in out
    assert (tmp_path / "live.png").stat().st_size > 10_000
    assert lutserve_main(["evaluate", str(paper_small_table), "--samples", "200", "--live",
                          "holistic", "--json"]) == 0
    import json

    scores = json.loads(capsys.readouterr().out)
    assert scores[0]["live"] == "holistic" and scores[0]["violations"] == 0


def test_evaluate_bad_options(paper_small_table, capsys):
    import pytest

    for argv in (["--samples", "0"], ["--live", "greedy"], ["--samples", "x"]):
        with pytest.raises(SystemExit) as exc:
            lutserve_main(["evaluate", str(paper_small_table), *argv])
        assert exc.value.code == 2
    assert lutserve_main(["evaluate", "missing.zarr"]) == 1
