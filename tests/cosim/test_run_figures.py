"""The figures of a run, drawn from its run files alone: plans_detail.parquet against the planner
calls, what trajectory.png, timeline.png and spacetime.png draw, the animation, and
`cosim plot DIR` redrawing a run directory (and refusing what is not one)."""
import shutil

import numpy as np
import pandas as pd
import pytest
import yaml
from PIL import Image

from cosim import plot_style
from cosim.cli import main
from cosim.plot_animation import frame_steps
from cosim.plot_data import classify, load_run
from cosim.plot_trajectory import FOOTPRINT_EVERY
from tests.conftest import SCENARIOS, make_scenario

FIGURES = ["trajectory.png", "inputs.png", "speeds.png", "timeline.png", "spacetime.png"]


@pytest.fixture(scope="module")
def plotted(tmp_path_factory):
    """The seed case with one oncoming car 1400 m ahead and an oncoming stream, with --plot."""
    d = tmp_path_factory.mktemp("figures")
    data = yaml.safe_load((SCENARIOS / "seed_oncoming_car.yaml").read_text())
    data["simulation"]["duration"] = 30
    data["flows"] = [{"id": "onc", "lane": "left", "rate": 300, "speed": 21.0, "begin": 15,
                      "length": 12.0}]
    scn = d / "s.yaml"
    scn.write_text(yaml.safe_dump(data))
    out = d / "run"
    assert main(["run", str(scn), "--out", str(out), "--plot"]) == 0
    return out


def test_plot_writes_every_figure_and_the_plans_they_draw(plotted):
    for f in FIGURES:
        assert (plotted / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f
    listed = (plotted / ".cosim-files").read_text().splitlines()
    assert set(FIGURES) | {"plans_detail.parquet", "scenario.yaml"} <= set(listed)
    data = load_run(plotted)
    calls = pd.read_csv(plotted / "plans.csv")
    accepted = calls[calls.accepted.astype(str) == "True"]
    assert [p.t for p in data.plans] == pytest.approx(accepted.t.tolist())
    solved = [p for p in data.plans if p.status == "solved"]
    assert solved and all(len(p.corridor["x"]) == len(p.corridor["ymin"]) > 10 for p in solved)
    ego_y = data.trace.set_index("t").y
    for p in data.plans:
        # a solved plan starts at its call, a kept one is the plan it keeps
        assert p.traj["t"][0] <= p.t + 1e-9 and np.all(np.diff(p.traj["t"]) > 0)
        if p.status == "solved":
            assert p.traj["t"][0] == pytest.approx(p.t)
        # in the road frame, where the ego was (within its tracking error)
        assert np.interp(p.t, p.traj["t"], p.traj["y"]) == pytest.approx(ego_y[round(p.t, 6)], abs=0.3)


def test_vehicles_are_classed_by_lane_and_direction(plotted):
    traffic = load_run(plotted).traffic
    by_id = traffic.groupby("id").cls.agg(set)
    assert by_id["lead"] == {"ahead"} and by_id["oncoming_car"] == {"oncoming"}
    assert all(c == {"oncoming"} for i, c in by_id.items() if i.startswith("onc."))
    assert (traffic[traffic.id.str.startswith("onc.")].length == 12.0).all()   # the flow's size
    # a SUMO car overtaking through the oncoming lane drives +x in the left lane
    fake = pd.DataFrame({"id": ["a", "a", "b", "b"], "t": [0, 1, 0, 1], "x": [10, 30, 500, 480],
                         "y": [1.7, 1.7, -1.7, -1.7]})
    assert classify(fake, "two_way").tolist() == ["adjacent"] * 2 + ["oncoming_in_ego_lane"] * 2


@pytest.fixture
def figures(monkeypatch):
    """The figures as drawn, instead of saved."""
    drawn = {}

    def keep(fig, path, dpi=None):
        drawn[path.name] = fig
        return path

    for mod in ("cosim.plots", "cosim.plot_trajectory", "cosim.plot_spacetime"):
        monkeypatch.setattr(f"{mod}.save", keep)
    return drawn


def test_figures_draw_the_other_vehicles_over_the_whole_range(plotted, figures):
    from cosim.plots import plot_run

    data = load_run(plotted)
    plot_run(plotted, data)
    ax = figures["trajectory.png"].axes[0]
    x0, x1 = ax.get_xlim()
    assert x0 < data.trace.x.min() and x1 > data.trace.x.max()
    lines = [l for l in ax.get_lines() if l.get_linestyle() in ("-", "--")
             and len(set(l.get_ydata())) == 1]
    assert len(lines) == 3 and all(tuple(l.get_xdata()) == (0, 1) for l in lines)   # axhline
    every = FOOTPRINT_EVERY
    shown = data.traffic[data.traffic.x.between(x0, x1)]
    on_time = np.isclose(shown.t % every, 0.0) | np.isclose(shown.t % every, every)
    patches = sum(len(c.get_paths()) for c in ax.collections if c.get_paths() and
                  type(c).__name__ == "PatchCollection")
    ego_on_time = int((np.isclose(data.trace.t % every, 0.0)
                       | np.isclose(data.trace.t % every, every)).sum())
    assert patches == int(on_time.sum()) + ego_on_time
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"same direction, ego lane", "oncoming, left lane", "planned trajectories"} <= set(labels)
    # inputs and speeds: the shaded overtake spans have a legend entry
    for name in ("inputs.png", "speeds.png"):
        for a in figures[name].axes:
            assert "overtake mode" in [t.get_text() for t in a.get_legend().get_texts()]
    # timeline: not clipped (the oncoming car starts 1400 m ahead), one colour per vehicle
    a2 = figures["timeline.png"].axes[1]
    lo, hi = a2.get_ylim()
    assert hi > 1000 and lo < -100
    colours = [l.get_color() for l in a2.get_lines()[1:]]
    assert len(colours) == data.traffic.id.nunique() and len(set(map(str, colours))) == len(colours)
    # spacetime: every vehicle's x against t, coloured by its class
    st = figures["spacetime.png"].axes[0]
    segs = st.collections[0].get_segments()
    assert len(segs) > 0.9 * (len(data.traffic) - data.traffic.id.nunique())
    assert len({tuple(c) for c in st.collections[0].get_colors()}) == 2   # ahead, oncoming


def test_animation_follows_the_ego(plotted, tmp_path):
    d = tmp_path / "run"
    shutil.copytree(plotted, d)
    assert main(["plot", str(d), "--animate"]) == 0
    data = load_run(d)
    with Image.open(d / "animation.gif") as im:
        assert im.n_frames == len(frame_steps(data)) == 151       # 30 s at 0.2 s a frame
        assert im.size == (640, 208)
    assert "animation.gif" in (d / ".cosim-files").read_text().splitlines()


def test_cosim_plot_redraws_from_the_run_files_alone(plotted, tmp_path, capsys):
    d = tmp_path / "run"
    shutil.copytree(plotted, d)
    for f in FIGURES:
        (d / f).unlink()
    (d / "plans_detail.parquet").unlink()
    assert main(["plot", str(d)]) == 0
    assert all((d / f).is_file() for f in FIGURES)
    assert "no plans_detail.parquet: planned paths and corridors are not drawn" in capsys.readouterr().err
    # a run directory of an older version has no scenario.yaml: --scenario names it
    (d / "scenario.yaml").rename(tmp_path / "s.yaml")
    assert main(["plot", str(d)]) == 2
    assert "scenario.yaml: missing" in capsys.readouterr().err
    assert main(["plot", str(d), "--scenario", str(tmp_path / "s.yaml")]) == 0


def test_vector_figures_for_papers_are_whole_and_reproducible(plotted, tmp_path, capsys):
    # pdf from cosim run --plot, svg from cosim plot; twice, into directories of other names
    heads = {"pdf": b"%PDF-", "svg": b"<?xml"}
    drawn = {}
    for name in ("a", "other name"):
        d = tmp_path / name
        scn = plotted.parent / "s.yaml"
        assert main(["run", str(scn), "--out", str(d), "--plot", "--figure-format", "pdf"]) == 0
        assert main(["plot", str(d), "--figure-format", "svg"]) == 0
        for fmt in ("pdf", "svg"):
            for f in FIGURES:
                vector = d / f.replace(".png", f".{fmt}")
                data = vector.read_bytes()
                assert data.startswith(heads[fmt]) and len(data) > 5000, vector
                drawn.setdefault(vector.name, set()).add(data)
        assert not any((d / f).exists() for f in FIGURES)           # no png asked for
        listed = set((d / ".cosim-files").read_text().splitlines())
        assert {f.replace(".png", ".pdf") for f in FIGURES} <= listed
    # no creation date, no random ids: the same run draws the same bytes
    assert all(len(v) == 1 for v in drawn.values()), [k for k, v in drawn.items() if len(v) > 1]
    assert b"<dc:date>" not in next(iter(drawn["trajectory.svg"]))
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:        # a usage error: argparse's exit
        main(["plot", str(tmp_path / "a"), "--figure-format", "eps"])
    assert stop.value.code == 2
    assert "--figure-format: invalid choice: 'eps'" in capsys.readouterr().err


def test_cosim_plot_refuses_what_is_not_a_run_directory(tmp_path, capsys):
    (tmp_path / "scenario.yaml").write_text(yaml.safe_dump(make_scenario()))
    assert main(["plot", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"{tmp_path / 'trace.csv'}: missing: not the directory of a cosim run "
                   f"(cosim run --out DIR writes it)"]
    assert main(["plot", str(tmp_path / "nowhere")]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_mp4_without_ffmpeg_is_refused_before_the_run(monkeypatch, tmp_path, capsys):
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    scn = tmp_path / "s.yaml"
    scn.write_text(yaml.safe_dump(make_scenario()))
    out = tmp_path / "out"
    assert main(["run", str(scn), "--out", str(out), "--animate", "--animation-format", "mp4"]) == 2
    assert "--animation-format mp4: ffmpeg is not installed" in capsys.readouterr().err
    assert not (out / "summary.json").exists()


def test_plain_runs_write_no_plans_detail(tmp_path):
    scn = tmp_path / "s.yaml"
    scn.write_text(yaml.safe_dump(make_scenario(planner={}, traffic=[
        {"id": "lead", "lane": "ego", "x": 160, "speed": 15.0}])))
    assert main(["run", str(scn), "--out", str(tmp_path / "a")]) == 0
    assert not (tmp_path / "a" / "plans_detail.parquet").exists()
    assert main(["run", str(scn), "--out", str(tmp_path / "b"), "--plans-detail"]) == 0
    assert len(load_run(tmp_path / "b").plans) > 0
    assert not any((tmp_path / "b" / f).exists() for f in FIGURES)


def test_style_colours_cover_every_class():
    from cosim.plot_data import CLASSES

    assert set(plot_style.CLASS_COLOURS) == set(CLASSES)
