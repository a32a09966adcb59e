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
    # the time shift on a 2-D table: fewer live solves with a t_elapsed
    assert lutserve_main(["evaluate", str(paper_small_table), "--samples", "200", "--live",
                          "holistic", "--json", "--time-shift", "on"]) == 0
    on = json.loads(capsys.readouterr().out)
    assert on[0]["elapsed_fallback_rate"] < scores[0]["elapsed_fallback_rate"]
    assert on[0]["fallback_rate"] == scores[0]["fallback_rate"]


def test_evaluate_bad_options(paper_small_table, capsys):
    import pytest

    for argv in (["--samples", "0"], ["--live", "greedy"], ["--samples", "x"],
                 ["--time-shift", "yes"], ["--time-shift"]):
        with pytest.raises(SystemExit) as exc:
            lutserve_main(["evaluate", str(paper_small_table), *argv])
        assert exc.value.code == 2
    assert lutserve_main(["evaluate", "missing.zarr"]) == 1


def test_lutgen_plot_draws_the_nominal_slice_of_an_n_d_table(speed_table, tmp_path, capsys):
    assert lutgen_main(["plot", str(speed_table), "--out", str(tmp_path / "m")]) == 0
    files = capsys.readouterr().out.split()
    assert len(files) == 7 and all((tmp_path / "m" / f.split("/")[-1]).stat().st_size > 10_000
                                   for f in files)
    assert lutserve_main(["evaluate", str(speed_table), "--samples", "400", "--map",
                          str(tmp_path / "live.png")]) == 0
    out = capsys.readouterr().out
    assert "fallback by v_d" in out and "fallback by t_elapsed" in out
    assert (tmp_path / "live.png").stat().st_size > 10_000


def test_lutgen_plot_draws_both_planes_of_a_3d_table(table_3d, tmp_path, capsys):
    out = tmp_path / "m3"
    assert lutgen_main(["plot", str(table_3d), "--out", str(out)]) == 0
    files = capsys.readouterr().out.split()
    names = {f.split("/")[-1] for f in files}
    for field in ("T_s0", "T_s1", "p_x", "p_y", "live", "cost_difference"):
        assert f"map_{field}.png" in names and f"lateral_map_{field}.png" in names
    assert len(files) == 16 and all((out / n).stat().st_size > 10_000 for n in names)
    assert lutserve_main(["evaluate", str(table_3d), "--samples", "300", "--live", "holistic",
                          "--map", str(tmp_path / "live.png")]) == 0
    text = capsys.readouterr().out
    assert "(x, xdot, y, ydot), half of them left stances" in text
    assert (tmp_path / "live.png").stat().st_size > 10_000
    assert (tmp_path / "live_lateral.png").stat().st_size > 10_000
