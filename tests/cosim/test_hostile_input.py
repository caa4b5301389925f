"""Hostile input ends within seconds with exit status 2 and a message naming the file and what
is wrong; valid files that used to end in `error` (or ran with the wrong physics) run right.

Small hostile files are in tests/data/bad/ (test_validation.py runs each through validate, run
and batch); here: the whole corpus in one real process against the time and memory limits, and
the inputs that cannot be files of the corpus (pipes, devices, unreadable and large files, a
--scheduler address that is not Dask)."""
import contextlib
import ctypes
import os
import shutil
import socket
import threading

import pandas as pd
import pytest
from test_validation import BAD, expected

from cosim.runner import run_scenario
from cosim.scenario import parse_scenario
from tests.conftest import SCENARIOS, make_scenario
from tests.proc_helpers import run_cosim

LIMIT_S = 5.0
LIMIT_MB = 500.0


def test_the_whole_corpus_is_refused_within_the_time_and_memory_limits():
    d = run_cosim(["validate", *BAD], timeout=60)
    assert d.returncode == 2 and not d.killed and "Traceback" not in d.stderr
    # every file of the corpus in one process: each one took less than all of them together
    assert d.seconds < LIMIT_S and d.peak_mb < LIMIT_MB, (d.seconds, d.peak_mb)
    for path in BAD:
        assert any(ln.startswith(f"{path}: ") and expected(path) in ln
                   for ln in d.stderr.splitlines()), path


def special_file(kind: str, tmp_path):
    if kind == "fifo":
        path = tmp_path / "pipe.yaml"
        os.mkfifo(path)           # nobody ever writes: reading it would block forever
        return path
    return kind


@pytest.mark.parametrize("kind,command", [("fifo", "validate"), ("fifo", "run"), ("fifo", "batch"),
                                          ("/dev/zero", "validate"), ("/dev/urandom", "validate")])
def test_pipes_and_devices_are_refused_without_reading_them(kind, command, tmp_path):
    path = special_file(kind, tmp_path)
    args = [command, path] + (["--out", tmp_path / "out"] if command != "validate" else [])
    d = run_cosim(args, timeout=30)
    assert not d.killed and d.returncode == 2, d.stderr
    assert d.seconds < LIMIT_S and d.peak_mb < LIMIT_MB
    assert f"{path}: not a regular file" in d.stderr and "Traceback" not in d.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["validate", "run", "batch", "search"])
def test_a_directory_is_refused_naming_it(command, tmp_path):
    d_in = tmp_path / "scenarios.yaml"        # a directory with a file's name
    d_in.mkdir()
    args = [command, d_in] + (["--out", tmp_path / "out"] if command != "validate" else [])
    d = run_cosim(args, timeout=30)
    assert not d.killed and d.returncode == 2, d.stderr
    assert f"{d_in}: is a directory, not a file" in d.stderr and "Traceback" not in d.stderr
    assert not (tmp_path / "out").exists()


def _without_root_read_override():
    """In the child: drop the capabilities that let root read any file (CAP_DAC_OVERRIDE,
    CAP_DAC_READ_SEARCH) from its bounding set, so the exec'd command runs as an ordinary user
    would as far as reading is concerned."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2):
        if libc.prctl(24, cap, 0, 0, 0) != 0:       # PR_CAPBSET_DROP
            os._exit(99)


def test_a_file_without_read_permission_is_a_clear_error(tmp_path):
    f = tmp_path / "secret.yaml"
    shutil.copy(SCENARIOS / "free_road_cruise.yaml", f)
    f.chmod(0)
    preexec = _without_root_read_override if os.geteuid() == 0 else None
    d = run_cosim(["validate", f], timeout=30, preexec_fn=preexec)
    if d.returncode == 99:
        pytest.skip("cannot drop root's read capabilities here")
    assert d.returncode == 2 and f"{f}: cannot read the file (Permission denied)" in d.stderr
    assert "Traceback" not in d.stderr


@pytest.mark.parametrize("body,message", [
    # about a million values: the pure-Python YAML loader took half a minute on it
    ("description: [" + "0, " * 600_000 + "0]\n", "the document expands to more than 100000 values"),
    # 900 000 levels of nesting: a RecursionError before (libyaml's parser stops at 1000 levels
    # before our limit of 50 is reached, the 500-level file of the corpus meets ours)
    ("description: " + "[" * 900_000 + "]" * 900_000 + "\n", "exceeded maximum nesting depth"),
])
def test_large_generated_documents_are_refused_fast(body, message, tmp_path):
    f = tmp_path / "large.yaml"
    f.write_text("name: large\n" + body)
    assert 1_000_000 < f.stat().st_size < 2_000_000        # under the file size limit
    d = run_cosim(["validate", f], timeout=60)
    assert d.returncode == 2 and not d.killed and "Traceback" not in d.stderr
    assert d.seconds < LIMIT_S and d.peak_mb < LIMIT_MB, (d.seconds, d.peak_mb)
    assert f"{f}: " in d.stderr and message in d.stderr


# ------------------------------------------------------------------ the step SUMO really takes

@pytest.mark.parametrize("step", [0.001, 0.013, 0.04])
def test_sumo_steps_exactly_the_scenario_step(step, tmp_path):
    # SUMO keeps time in whole milliseconds: every step the validator accepts is one it takes
    # exactly, so a constant-speed car is where x0 + v t says at every step
    steps = 150
    s = parse_scenario(make_scenario(
        simulation={"duration": round(steps * step, 9), "step": step, "seed": 1},
        ego={"x": 100, "speed": 10.0, "set_speed": 10.0},
        traffic=[{"id": "lead", "lane": "ego", "x": 300, "speed": 10.0}]), "test.yaml")
    assert run_scenario(s, tmp_path)["error"] == ""
    lead = pd.read_csv(tmp_path / "traffic.csv").query("id == 'lead'")
    assert len(lead) == steps + 1
    assert (lead.t.to_numpy() == [k * step for k in range(steps + 1)]).all()
    assert abs(lead.x - (300.0 + 10.0 * lead.t)).max() < 1e-6


# ------------------------------------------------------------ valid files that used to fail

def run(tmp_path, **blocks):
    summary = run_scenario(parse_scenario(make_scenario(**blocks), "test.yaml"), tmp_path)
    return summary, pd.read_csv(tmp_path / "trace.csv"), pd.read_csv(tmp_path / "traffic.csv")


@pytest.mark.parametrize("driver", ["planner", "sumo"])
def test_an_ego_starting_above_the_speed_limit_brakes_to_its_set_speed(driver, tmp_path):
    s, tr, _ = run(tmp_path, ego={"x": 100, "speed": 30.0, "set_speed": 22.0, "driver": driver},
                   planner={}, simulation={"duration": 30, "step": 0.05, "seed": 1})
    assert s["error"] == "" and s["outcome"] == "no_overtake"
    assert tr.vx.iloc[0] == 30.0 and (tr.vx[tr.t <= 1.0].diff().dropna() < 0).all()
    assert tr.vx[tr.t > 20].between(21.9, 22.1).all()


def test_a_car_faster_than_three_times_the_speed_limit_drives_at_its_speed(tmp_path):
    s, _, tf = run(tmp_path, road={"layout": "two_way", "length": 3000, "lane_width": 3.5, "speed_limit": 10.0},
                   ego={"x": 100, "speed": 9.0, "set_speed": 9.0},
                   traffic=[{"id": "fast", "lane": "left", "x": 1000, "speed": 60.0}])
    assert s["error"] == ""
    fast = tf[tf.id == "fast"]
    v = -(fast.x.diff() / fast.t.diff()).dropna()
    assert len(fast) > 100 and abs(v - 60.0).max() < 1e-6 and (fast.speed == 60.0).all()


def test_valid_batch_values_with_a_scalar_and_a_mapping_flow_speed(tmp_path):
    # a choice may mix the two forms a flow speed accepts: no false alarm from the type check
    from cosim.batch.batch_file import load_batch
    from tests.batch_helpers import write_base, write_batch

    write_base(tmp_path)
    b = load_batch(write_batch(tmp_path, {"scenario": "base.yaml", "runs": 2, "vary": {
        "flows.oncoming.speed": {"choice": [20, {"mean": 18, "std": 2}]},
        "planner.max_gaps": {"int_uniform": [1, 5]}, "ego.set_speed": {"uniform": [18, 22]}}}))
    assert list(b.vary) == ["flows.oncoming.speed", "planner.max_gaps", "ego.set_speed"]


# ------------------------------------------------------------------ a scheduler that is not Dask

@contextlib.contextmanager
def tcp_server(answer: bytes | None):
    """A real TCP server on localhost that accepts every connection and either never says a
    word (answer None) or replies `answer` to what it receives, keeping the connection open."""
    srv = socket.create_server(("127.0.0.1", 0))
    held = []

    def serve():
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            held.append(conn)
            if answer is not None:
                conn.recv(4096)
                conn.sendall(answer)

    threading.Thread(target=serve, daemon=True).start()
    try:
        yield srv.getsockname()[1]
    finally:
        srv.close()
        for c in held:
            c.close()


@pytest.mark.parametrize("answer,message", [
    (None, "no Dask scheduler answered within 10 s"),
    (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n", "not a Dask scheduler"),
])
def test_a_scheduler_that_is_not_dask_ends_the_batch_with_exit_2(answer, message, tmp_path):
    out = tmp_path / "out"
    with tcp_server(answer) as port:
        address = f"tcp://127.0.0.1:{port}"
        d = run_cosim(["batch", SCENARIOS / "batch_seed_family.yaml", "--out", out,
                       "--scheduler", address], timeout=120)
    assert d.returncode == 2 and not d.killed and d.seconds < 30, (d.seconds, d.stderr)
    assert f"--scheduler {address}: {message}" in d.stderr and "Traceback" not in d.stderr
    assert not out.exists()
