"""Sweeps under interruption: Ctrl-C, a run's process that dies, a busy folder, and the
progress line that a stopped and restarted sweep reads back from its runs' files."""

import contextlib
import json
import os

import pytest

from ctco.experiments.sweep import run_sweep, status_of
from ctco.training.run_log import EPISODE_COLUMNS, last_task_seconds, read_csv
from tiny_sweeps import tiny


def start_sweep_process(root, runs, workers, options="", in_the_background=False):
    """A sweep started as `ctco sweep` would start it, in a process group of its own; in the
    background, SIGINT ignored, as a shell starts ``nohup ctco sweep ... &``."""
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent(
        f"""
        from ctco.experiments.specs import RunSpec
        from ctco.experiments.sweep import run_sweep
        runs = [RunSpec.from_dict(d) for d in {[r.as_dict() for r in runs]!r}]
        run_sweep(runs, {str(root)!r}, workers={workers}{options})
        """
    )
    command = [sys.executable, "-c", script]
    if in_the_background:  # the shell ignores SIGINT, and exec keeps it ignored
        command = ["sh", "-c", 'trap "" INT; exec "$0" "$@"', *command]
    env = {**os.environ, "PYTHONFAULTHANDLER": "1"}  # see `output_of`
    return subprocess.Popen(
        command,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )


def output_of(sweep, timeout):
    """What the sweep and its runs printed once all have exited. If one is still alive after
    ``timeout`` s, every process of the sweep's process group (its runs are in it) is sent
    SIGABRT, whose Python tracebacks (faulthandler) say where each was stuck, and the test
    fails with them (after SIGKILL, where one outlives SIGABRT)."""
    import signal
    import subprocess

    try:
        return sweep.communicate(timeout=timeout)[0]
    except subprocess.TimeoutExpired:
        pass
    output = ""
    for ending in (signal.SIGABRT, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(sweep.pid, ending)
        try:
            output = sweep.communicate(timeout=60)[0]
            break
        except subprocess.TimeoutExpired as still:
            output = still.output or ""
    pytest.fail(f"a process of the sweep was alive {timeout} s on; where each was:\n{output}")


def sweep_then_ctrl_c(root, runs, workers, ready):
    """Starts a sweep as `ctco sweep` would, waits until ``ready()``, sends Ctrl-C to its
    process group, and returns what it printed."""
    import os
    import signal
    import time

    sweep = start_sweep_process(root, runs, workers)
    deadline = time.monotonic() + 300
    while not ready() and time.monotonic() < deadline:
        time.sleep(0.2)
    os.killpg(sweep.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
    output = output_of(sweep, 300)
    return output


def test_ctrl_c_checkpoints_the_running_run_and_starts_no_waiting_one(tmp_path):
    import dataclasses

    runs = [tiny(b, seeds=(0,)) for b in (0, 1, 2)]
    long = [dataclasses.replace(r, minutes=20.0) for r in runs]  # never done before the Ctrl-C
    first = tmp_path / long[0].folder

    def learning():  # its first episode is logged: the loop runs, and listens for Ctrl-C
        return last_task_seconds(first / "metrics.csv") > 0

    output = sweep_then_ctrl_c(tmp_path, long, 1, learning)
    assert (first / "checkpoint.npz").exists(), output
    assert json.loads((first / "summary.json").read_text())["completed"] is False
    for waiting in long[1:]:
        assert not (tmp_path / waiting.folder / "config.json").exists(), output
    assert status_of(long[0], tmp_path).state == "partial"


def test_a_sweep_started_in_the_background_still_stops_on_sigint(tmp_path):
    """`nohup ctco sweep ... &` starts with SIGINT ignored; `kill -INT` while its first run is
    still starting (before its loop listens) must stop the sweep, not be lost (the soak test
    found a sweep that went on to finish every run)."""
    import dataclasses
    import signal
    import time

    long = [dataclasses.replace(tiny(b, seeds=(0,)), minutes=5.0) for b in (0, 1)]
    sweep = start_sweep_process(tmp_path, long, 1, in_the_background=True)
    while not (tmp_path / long[0].folder).exists():
        time.sleep(0.05)
    os.killpg(sweep.pid, signal.SIGINT)  # its run is importing JAX, or compiling
    output = output_of(sweep, 240)
    assert sweep.returncode != 0, output
    assert status_of(long[0], tmp_path).state in ("new", "partial"), output
    assert not (tmp_path / long[1].folder).exists(), output


def test_ctrl_c_at_a_sweeps_end_with_a_worker_idle_still_checkpoints(tmp_path):
    import dataclasses

    long = dataclasses.replace(tiny(0, seeds=(0,)), minutes=20.0)
    short = dataclasses.replace(tiny(1, seeds=(0,)), minutes=0.1)
    ended = tmp_path / short.folder / "summary.json"
    output = sweep_then_ctrl_c(tmp_path, [long, short], 2, ended.exists)
    assert status_of(short, tmp_path).state == "done", output
    assert (tmp_path / long.folder / "checkpoint.npz").exists(), output
    assert status_of(long, tmp_path).state == "partial", output


def write_metrics(folder, task_seconds, wall_seconds=None):
    folder.mkdir(parents=True, exist_ok=True)
    from ctco.training.run_log import CsvTable

    table = CsvTable(folder / "metrics.csv", EPISODE_COLUMNS)
    walls = wall_seconds or [0.0] * len(task_seconds)
    for t, wall in zip(task_seconds, walls, strict=True):
        row = {"task_seconds": float(t), "wall_seconds": float(wall)}
        table.append({c: 0 for c in EPISODE_COLUMNS} | row)


def test_the_last_task_time_is_read_from_the_end_of_a_long_metrics_file(tmp_path):
    from ctco.training.run_log import last_task_seconds

    assert last_task_seconds(tmp_path / "missing.csv") == 0.0
    write_metrics(tmp_path / "short", [])
    assert last_task_seconds(tmp_path / "short" / "metrics.csv") == 0.0
    # seeds of a population end episodes in turn; thousands of rows, more than the tail read
    write_metrics(tmp_path / "long", [20.0 * (i // 5 + 1) + (i % 5) * 0.01 for i in range(4000)])
    assert last_task_seconds(tmp_path / "long" / "metrics.csv") == pytest.approx(16000.04)
    with (tmp_path / "long" / "metrics.csv").open("a") as f:
        f.write("3,801,160")  # a row being written
    assert last_task_seconds(tmp_path / "long" / "metrics.csv") == pytest.approx(16000.04)
    episodes = read_csv(tmp_path / "long" / "metrics.csv")  # the report reads it meanwhile
    assert len(episodes["task_seconds"]) == 4000 and episodes["task_seconds"].max() == 16000.04


def test_cutting_the_metrics_back_on_resume_replaces_the_file_whole(tmp_path):
    from ctco.training.run_log import CsvTable

    write_metrics(tmp_path, [20.0, 40.0, 60.0])
    table = CsvTable(tmp_path / "metrics.csv", EPISODE_COLUMNS)
    table.truncate(2)
    assert list(read_csv(tmp_path / "metrics.csv")["task_seconds"]) == [20.0, 40.0]
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.csv"]  # no partial file left


def test_a_resumed_table_keeps_the_columns_its_file_was_written_with(tmp_path):
    """A run written by an older version (no ``return_after_jump`` column) resumes: its rows
    go on under its own header, the new column left out, and every row reads back whole."""
    from ctco.training.run_log import CsvTable

    write_metrics(tmp_path, [20.0, 40.0])
    table = CsvTable(tmp_path / "metrics.csv", [*EPISODE_COLUMNS, "return_after_jump"])
    assert table.columns == EPISODE_COLUMNS
    table.append({c: 0 for c in EPISODE_COLUMNS} | {"task_seconds": 60.0, "return_after_jump": 1})
    rows = read_csv(tmp_path / "metrics.csv")
    assert list(rows["task_seconds"]) == [20.0, 40.0, 60.0] and "return_after_jump" not in rows


def test_progress_counts_task_time_and_estimates_the_time_left_from_the_pace(tmp_path):
    from ctco.experiments.sweep import Progress, RunStatus

    a, b, c = (tiny(x) for x in (0, 1, 2))  # 30 task-seconds each
    statuses = [
        RunStatus(a, tmp_path / a.folder, "done"),
        RunStatus(b, tmp_path / b.folder, "partial"),
        RunStatus(c, tmp_path / c.folder, "new"),
    ]
    write_metrics(tmp_path / b.folder, [6.0])
    now = [100.0]
    lines = []
    progress = Progress(statuses, lines.append, workers=2, clock=lambda: now[0])
    progress.running = 2
    progress.report()
    # two seeds each: a task second of a run is two seed-task-seconds
    assert lines[-1] == "sweep: 1/3 done, 2 running, 0 failed, 0 waiting; 72 of 180 seed-task-s"
    write_metrics(tmp_path / b.folder, [18.0])  # b: 6 -> 18 task-s
    write_metrics(tmp_path / c.folder, [6.0])
    now[0] = 118.0  # 18 task-s in 2 x 18 busy s: b's 12 and c's 24 left end in 48 s
    progress.report()
    assert lines[-1].endswith("108 of 180 seed-task-s, about 1 min left")
    progress.finished(tmp_path / c.folder, {"error": "ValueError: boom"})
    progress.report()  # the failed run owes nothing: b's 12 task-s are left
    assert lines[-1].startswith("sweep: 1/3 done, 1 running, 1 failed, 0 waiting; 108 of 132")


def test_time_left_takes_each_configurations_own_pace_from_its_runs_metrics(tmp_path):
    """A configuration whose parts have shown a pace (task and wall time in their metrics,
    across parts) is estimated at it; one without any at the sweep's pace."""
    import dataclasses

    from ctco.experiments.specs import split_seeds
    from ctco.experiments.sweep import Progress, RunStatus
    from ctco.training.run_log import last_task_and_wall_seconds

    slow_first, slow_second = split_seeds(tiny(0), 1)  # 30 task-s, one seed each
    fast = dataclasses.replace(tiny(1, seeds=(0,)), part=True)
    folders = [tmp_path / r.folder for r in (slow_first, slow_second, fast)]
    statuses = [
        RunStatus(slow_first, folders[0], "done"),
        RunStatus(slow_second, folders[1], "partial"),
        RunStatus(fast, folders[2], "new"),
    ]
    write_metrics(folders[0], [10.0, 30.0], [1000.0, 3000.0])  # 0.01 task-s per wall s
    write_metrics(folders[1], [5.0], [500.0])
    now, lines = [0.0], []
    progress = Progress(statuses, lines.append, workers=1, clock=lambda: now[0])
    progress.running = 1
    write_metrics(folders[2], [10.0])  # no wall time: the sweep's pace, 10 task-s in 10 busy s
    now[0] = 10.0
    progress.report()
    # slow: (30 + 5) task-s in 3,500 s; its 25 task-s left take 2,500 s; fast's 20 take 20 s
    assert lines[-1].endswith("45 of 90 seed-task-s, about 42 min left")
    assert last_task_and_wall_seconds(folders[0] / "metrics.csv") == (30.0, 3000.0)
    assert last_task_and_wall_seconds(tmp_path / "none.csv") == (0.0, 0.0)


def test_time_left_counts_the_workers_the_remaining_runs_can_use():
    from ctco.experiments.sweep import Progress

    now = [0.0]
    progress = Progress([], lambda line: None, workers=2, clock=lambda: now[0])
    progress.running = 2
    now[0] = 10.0  # 10 task-s trained in 2 x 10 busy s: 0.5 task-s per s and worker
    assert progress.wall_seconds_left([30.0, 30.0, 30.0, 30.0], 10.0) == pytest.approx(120.0)
    assert progress.wall_seconds_left([0.0, 30.0], 10.0) == pytest.approx(60.0)  # one run left
    assert progress.wall_seconds_left([40.0, 10.0, 10.0], 10.0) == pytest.approx(80.0)
    progress.running = 1  # from here one worker is busy: 5 more task-s in 10 s
    now[0] = 20.0
    assert progress.wall_seconds_left([30.0], 15.0) == pytest.approx(30.0 / (15.0 / 30.0))
    assert Progress([], print, clock=lambda: 0.0).wall_seconds_left([30.0], 0.0) is None
    # a finished run without a pace of its own (no sweep pace yet) does not hide the others'
    fresh = Progress([], print, workers=1, clock=lambda: 0.0)
    assert fresh.wall_seconds_left([0.0, 20.0], 0.0, [None, 0.1]) == pytest.approx(200.0)


CRASHING_SWEEP = """
import json, os, pathlib, sys
from ctco.experiments import sweep
from ctco.experiments.specs import RunSpec

def dies_or_trains(spec_dict, folder, sender, extend, checkpoint_every):
    if "warmup_seconds1" in folder:
        os._exit(9)  # as a process killed for memory would, without a word
    sweep.run_in_child(spec_dict, folder, sender, extend, checkpoint_every)

if __name__ == "__main__":
    root = pathlib.Path(sys.argv[1])
    runs = [RunSpec.from_dict(d) for d in json.loads(sys.argv[2])]
    statuses = [sweep.status_of(r, root) for r in runs]
    progress = sweep.Progress(statuses, print, workers=2)
    outcomes = sweep.run_local(statuses, 2, None, progress, child=dies_or_trains)
    print(json.dumps({s.spec.folder: o for s, o in outcomes}))
"""


def test_a_run_whose_process_dies_is_named_and_the_others_go_on(tmp_path):
    import subprocess
    import sys

    runs = [tiny(0, seeds=(0,)), tiny(1, seeds=(0,)), tiny(2, seeds=(0,))]
    script = tmp_path / "crashing_sweep.py"
    script.write_text(CRASHING_SWEEP)
    done = subprocess.run(
        [sys.executable, str(script), str(tmp_path), json.dumps([r.as_dict() for r in runs])],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    outcomes = json.loads(done.stdout.strip().splitlines()[-1])
    died = outcomes[runs[1].folder]["error"]
    assert died == "the run's process died (exit code 9) before it returned"
    assert outcomes[runs[0].folder] == outcomes[runs[2].folder] == {"completed": True}
    assert status_of(runs[1], tmp_path).state == "failed"
    assert died in (tmp_path / runs[1].folder / "error.txt").read_text()
    assert [status_of(r, tmp_path).state for r in (runs[0], runs[2])] == ["done", "done"]


def test_a_second_sweep_on_a_busy_folder_a_file_as_folder_and_backward_seeds_are_named(
    tmp_path, capsys
):
    from ctco.cli import main
    from ctco.experiments.sweep import _only_sweep_in

    busy = rf"another sweep is running in .* \(process {os.getpid()}\)"
    with _only_sweep_in(tmp_path), pytest.raises(ValueError, match=busy):  # a sweep there
        run_sweep([tiny(0)], tmp_path, say=lambda _: None)
    assert not (tmp_path / tiny(0).folder).exists()  # nothing started
    run_sweep([], tmp_path, say=lambda _: None)  # free again once it ends
    (tmp_path / "a_file").write_text("")
    with pytest.raises(ValueError, match="is a file; name a folder"):
        run_sweep([tiny(0)], tmp_path / "a_file", say=lambda _: None)
    with pytest.raises(SystemExit):
        main(["sweep", "table5_1", "--seeds", "5-2", "--dry-run"])
    assert "the seed range 5-2 runs backwards; write 2-5" in capsys.readouterr().err


def test_a_runs_process_is_asked_to_stop_when_the_sweeps_process_dies():
    import ctypes
    import signal
    import sys

    from ctco.experiments.sweep import stop_when_parent_dies
    from ctco.training.interrupts import STOP_SIGNAL

    if not sys.platform.startswith("linux"):
        pytest.skip("PR_SET_PDEATHSIG is Linux's")
    previous = ctypes.c_int(0)
    libc = ctypes.CDLL(None)
    libc.prctl(2, ctypes.byref(previous), 0, 0, 0)  # PR_GET_PDEATHSIG
    handler = signal.getsignal(STOP_SIGNAL)
    try:
        assert stop_when_parent_dies()
        asked = ctypes.c_int(0)
        libc.prctl(2, ctypes.byref(asked), 0, 0, 0)
        assert asked.value == STOP_SIGNAL != signal.SIGINT
    finally:
        libc.prctl(1, previous.value, 0, 0, 0)
        signal.signal(STOP_SIGNAL, handler)


def test_the_stop_signal_asks_for_one_stop_however_often_it_comes():
    import signal

    from ctco.training import interrupts

    class Owner:
        stop_requested = False

    owner = Owner()
    handler = signal.getsignal(interrupts.STOP_SIGNAL)
    try:
        with interrupts.StopOnInterrupt(owner):
            for _ in range(3):  # a second Ctrl-C would abort; this never does
                signal.raise_signal(interrupts.STOP_SIGNAL)
            assert owner.stop_requested
        early = Owner()  # before a loop listens: remembered, and the loop stops at once
        interrupts.listen_for_stop_signal()
        signal.raise_signal(interrupts.STOP_SIGNAL)
        with interrupts.StopOnInterrupt(early):
            assert early.stop_requested
    finally:
        interrupts._stop_signalled.clear()
        signal.signal(interrupts.STOP_SIGNAL, handler)


def kill_the_sweep_alone(root, runs, workers):
    """Starts a sweep in a session of its own, waits until every run learns, kill -9s the
    sweep's process (not its group) and waits for its runs to write their summaries. Returns
    the wall time of the kill and what the sweep printed before it."""
    import signal
    import time

    sweep = start_sweep_process(root, runs, workers, ", checkpoint_every=None")
    metrics = [root / r.folder / "metrics.csv" for r in runs]

    def episodes(m):
        return len(read_csv(m).get("seed", [])) if m.exists() else 0

    before = [episodes(m) for m in metrics]
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not all(
        episodes(m) > n for m, n in zip(metrics, before, strict=True)
    ):  # every run has ended an episode in this life
        time.sleep(0.5)
    killed = time.time()
    os.kill(sweep.pid, signal.SIGKILL)
    # EOF once every run has checkpointed and exited (they hold the pipe): on a busy machine
    # that took more than a minute once (2026-12-21, two test workers beside a sweep)
    output = output_of(sweep, 240)
    summaries = [root / r.folder / "summary.json" for r in runs]
    while time.monotonic() < deadline + 120 and not all(
        s.exists() and s.stat().st_mtime > killed for s in summaries
    ):
        time.sleep(0.5)
    return killed, output


def test_every_running_run_checkpoints_when_the_sweeps_process_is_killed(tmp_path):
    import dataclasses

    runs = [dataclasses.replace(tiny(b, seeds=(0,)), minutes=10.0) for b in (0, 1)]
    reached = [0.0, 0.0]
    for trial in range(2):  # killed, resumed by the next sweep, killed again
        killed, output = kill_the_sweep_alone(tmp_path, runs, workers=2)
        for i, run in enumerate(runs):
            folder = tmp_path / run.folder
            assert (folder / "checkpoint.npz").stat().st_mtime > killed, (trial, output)
            summary = json.loads((folder / "summary.json").read_text())
            assert summary["completed"] is False, (trial, output)
            assert status_of(run, tmp_path).state == "partial"
            task_seconds = summary["task_seconds_done"][0]
            assert task_seconds > reached[i], (trial, output)  # each life trained on
            reached[i] = task_seconds


def test_a_run_interrupted_before_its_loop_is_not_failed(tmp_path):
    import signal

    from ctco.experiments.backends import _outcome
    from ctco.experiments.sweep import RunStatus

    class Died:
        def __init__(self, code):
            self.exitcode = code

        def join(self):
            pass

    class Closed:
        def recv(self):
            raise EOFError

    status = RunStatus(tiny(0), tmp_path / "run", "new")
    assert _outcome(Died(-signal.SIGINT), Closed(), status) == {"completed": False}
    assert not (tmp_path / "run" / "error.txt").exists()
    killed = _outcome(Died(-signal.SIGKILL), Closed(), status)["error"]
    assert killed == "the run's process died (killed by SIGKILL; out of memory?) before it returned"
    assert "memory" not in _outcome(Died(3), Closed(), status)["error"]  # exit code 3


def test_a_stop_signal_that_comes_again_inside_its_handler_is_still_one_stop():
    """Linux sends the parent-death signal once per thread of the dead sweep, so it can come
    again while its handler runs. Here it comes again at every line the first handler runs
    (threading.Event.set holds a lock there: the old handler waited on it forever, and the
    run never stopped). The run's process must ask for one stop, say so once, and go on."""
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent(
        """
        import signal, sys
        from ctco.training import interrupts

        class Owner:
            stop_requested = False

        def handlers_running(frame):
            count = 0
            while frame is not None:
                count += frame.f_code.co_name in ("_stop", "_remember_stop")
                frame = frame.f_back
            return count

        again = []

        def tracer(frame, event, arg):
            if event == "line" and handlers_running(frame) == 1 and len(again) < 200:
                again.append(frame.f_code.co_name)
                signal.raise_signal(interrupts.STOP_SIGNAL)
            return tracer

        owner = Owner()
        with interrupts.StopOnInterrupt(owner):
            sys.settrace(tracer)
            signal.raise_signal(interrupts.STOP_SIGNAL)  # the nested ones run inside it too
            sys.settrace(None)
            print("requested", owner.stop_requested, "again", len(again))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    words = done.stdout.split()
    assert words[:2] == ["requested", "True"], done.stdout
    assert int(words[3]) > 0  # the signal did come again inside the handler
    assert done.stderr.count("asked to stop") == 1, done.stderr


def test_a_stop_signal_that_interrupts_a_write_to_stderr_still_stops():
    """A handler that prints while the run itself was writing to stderr gets RuntimeError
    ("reentrant call") from the stream: the message may be lost, the stop may not (the old
    handler printed first, and the error left the run training)."""
    import io
    import signal
    import sys

    from ctco.training import interrupts

    class Owner:
        stop_requested = False

    class RawThatIsInterrupted(io.RawIOBase):
        def writable(self):
            return True

        def write(self, data):
            if not owner.stop_requested:  # the signal lands while the run writes
                signal.raise_signal(interrupts.STOP_SIGNAL)
            return len(data)

    owner = Owner()
    stream = io.TextIOWrapper(io.BufferedWriter(RawThatIsInterrupted()), write_through=True)
    handler = signal.getsignal(interrupts.STOP_SIGNAL)
    stderr, sys.stderr = sys.stderr, stream
    try:
        with interrupts.StopOnInterrupt(owner):
            stream.write("the run's own line\n")
            stream.flush()  # the buffer's lock is held while its raw stream writes
            assert owner.stop_requested
    finally:
        sys.stderr = stderr
        interrupts._stop_signalled.clear()
        signal.signal(interrupts.STOP_SIGNAL, handler)
