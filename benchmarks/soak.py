"""Soak test: a sweep whose processes are killed at random for minutes ends as if never killed.

    python benchmarks/soak.py                  # up to 5 wall-minutes of kills, then finished
    python benchmarks/soak.py --minutes 2 --write   # and the record in docs/experiments.md
    python benchmarks/soak.py --backend ray --write  # the same through a local Ray instance

A sweep of tiny CTCO runs (point_mass_dense at 50 Hz, one seed, 8 runs of 2 task-minutes by
default, a checkpoint every 10 task seconds) runs once undisturbed into one folder, and again into
another while, every few seconds (uniform in 3-15 s of wall time), one of these happens:

- ``kill -9`` of the sweep's process alone (its runs are asked to stop, checkpoint and end);
- ``kill -9`` of one run's process (the sweep names it failed and goes on; with Ray, of one of
  Ray's worker processes running a run);
- ``kill -9`` of the whole process group (a crash of everything: each run loses what it did
  since its last checkpoint);
- Ctrl-C to the process group (the runs checkpoint; a second one would abort).

After each, the next sweep starts on the same folder (``retry_failed``, so runs killed outright
are retried from their checkpoints). When the time is up the last sweep finishes every run;
then every run's metrics.csv and eval.csv must equal the undisturbed sweep's, cell for cell
(wall times aside).

With ``--backend ray`` the sweep starts its own local Ray instance each time. Ray ends a job's
workers when its driver dies, so a ``kill -9`` of the sweep costs each run what it did since its
last checkpoint, as a kill of the group does; the kills come every 15-45 s, since Ray itself
takes several seconds to start.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import os
import pathlib
import platform
import random
import signal
import subprocess
import sys
import tempfile
import textwrap
import time

KINDS = ("sweep", "run", "group", "ctrl-c")
SCRIPT = textwrap.dedent(
    """
    import sys
    from ctco.experiments.specs import RunSpec
    from ctco.experiments.sweep import run_sweep
    runs = [
        RunSpec("ctco", "point_mass_dense", 50.0, (0,), RUN_MINUTES,
                (("n_rbf", 1), ("hidden", (32, 32)), ("batch_size", 16),
                 ("warmup_seconds", float(w))), f"warmup {w}")
        for w in range(NUMBER_OF_RUNS)
    ]
    result = run_sweep(runs, sys.argv[1], backend=BACKEND, workers=2, retry_failed=True,
                       checkpoint_every=10.0, say=lambda line: None)
    sys.exit(0 if len(result.done) == len(runs) else 3)
    """
)


KILL_INTERVALS = {"local": (3.0, 15.0), "ray": (15.0, 45.0)}
"""Wall seconds between kills, uniform in this range, per backend."""


def start_sweep(
    root: pathlib.Path, runs: int, run_minutes: float, backend: str
) -> subprocess.Popen:
    """Starts the sweep in a session of its own; what it says goes to ``root``'s ``.log``."""
    script = (
        SCRIPT.replace("NUMBER_OF_RUNS", str(runs))
        .replace("RUN_MINUTES", repr(run_minutes))
        .replace("BACKEND", repr(backend))
    )
    with root.with_suffix(".log").open("a") as log:
        return subprocess.Popen(
            [sys.executable, "-c", script, str(root)],
            start_new_session=True,
            stdout=log,
            stderr=subprocess.STDOUT,
        )


def last_words(root: pathlib.Path) -> str:
    lines = [line for line in root.with_suffix(".log").read_text().splitlines() if line.strip()]
    return lines[-1] if lines else "(nothing)"


def processes() -> dict[int, tuple[int, int, str]]:
    """Every process as pid -> (parent pid, session id, command line), from Linux's /proc."""
    out = {}
    for entry in pathlib.Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except (OSError, UnicodeDecodeError):
                continue
            out[int(entry.name)] = (int(fields[1]), int(fields[3]), command)
    return out


def run_processes(sweep_pid: int, backend: str) -> list[int]:
    """The processes training the sweep's runs: its children, or Ray's workers running a run."""
    if backend == "local":
        return [pid for pid, (parent, _, _) in processes().items() if parent == sweep_pid]
    return [
        pid
        for pid, (_, session, command) in processes().items()
        if session == sweep_pid and command.startswith("ray::_train_run")
    ]


def in_session(sid: int) -> list[int]:
    return [pid for pid, (_, session, _) in processes().items() if session == sid]


def wait_for_session(sid: int, timeout: float = 120.0) -> None:
    """Until every process the sweep started has ended (Ray's agents take up to a minute or
    so after their raylet has gone); then kills what is left."""
    deadline = time.monotonic() + timeout
    while in_session(sid) and time.monotonic() < deadline:
        time.sleep(0.2)
    for pid in in_session(sid):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def kill_one(sweep: subprocess.Popen, kind: str, rng: random.Random, backend: str) -> bool:
    """Does ``kind`` to the running sweep; False if there was nothing of that kind to kill."""
    if kind == "sweep":
        sweep.kill()
    elif kind == "run":
        runs = run_processes(sweep.pid, backend)
        if not runs:
            return False
        os.kill(rng.choice(runs), signal.SIGKILL)
        return True
    elif kind == "group":
        os.killpg(sweep.pid, signal.SIGKILL)
    else:
        os.killpg(sweep.pid, signal.SIGINT)
    return True


def compare(reference: pathlib.Path, soaked: pathlib.Path) -> list[str]:
    """What differs between the two sweeps' runs (empty: every cell equal)."""
    import numpy as np

    from ctco.training.run_log import read_csv

    problems = []
    for run in sorted(p.name for p in reference.iterdir() if p.is_dir()):
        for table in ("metrics.csv", "eval.csv"):
            a, b = read_csv(reference / run / table), read_csv(soaked / run / table)
            for column in (c for c in a if c != "wall_seconds"):
                if column not in b or a[column].shape != b[column].shape:
                    problems.append(f"{run}/{table}: {column} has another length")
                elif not np.array_equal(a[column], b[column]):
                    problems.append(f"{run}/{table}: {column} differs")
    return problems


def soak(minutes: float, seed: int, runs: int, run_minutes: float, backend: str) -> dict:
    rng = random.Random(seed)
    work = pathlib.Path(tempfile.mkdtemp(prefix="ctco-soak-"))
    reference, soaked = work / "reference", work / "soaked"
    start = time.perf_counter()
    undisturbed_sweep = start_sweep(reference, runs, run_minutes, backend)
    assert undisturbed_sweep.wait() == 0, "the undisturbed sweep failed"
    wait_for_session(undisturbed_sweep.pid)
    undisturbed = time.perf_counter() - start
    kills = dict.fromkeys(KINDS, 0)
    early: list[str] = []  # sweeps that ended by themselves without finishing
    deadline = time.monotonic() + 60.0 * minutes
    while time.monotonic() < deadline:
        sweep = start_sweep(soaked, runs, run_minutes, backend)
        wait = rng.uniform(*KILL_INTERVALS[backend])
        with contextlib.suppress(subprocess.TimeoutExpired):
            sweep.wait(timeout=wait)
        if sweep.poll() is not None:  # it ended before the kill
            print(f"soak: the sweep ended by itself within {wait:.1f} s, code {sweep.returncode}")
            if sweep.returncode != 0:
                early.append(f"exit code {sweep.returncode}: {last_words(soaked)}")
            wait_for_session(sweep.pid)
            break
        kind = rng.choice(KINDS)
        if kill_one(sweep, kind, rng, backend):
            kills[kind] += 1
        if kind == "run":
            time.sleep(rng.uniform(0.0, 3.0))  # the others go on a little, then the sweep goes
            sweep.kill()
        sweep.wait()
        wait_for_session(sweep.pid)
        print(f"soak: {kind} after {wait:.1f} s; {sum(kills.values())} kills so far", flush=True)
    last = start_sweep(soaked, runs, run_minutes, backend)
    code = last.wait()
    wait_for_session(last.pid)
    return {
        "kills": kills,
        "finished": code == 0,
        "problems": [f"a sweep ended by itself, {e}" for e in early]
        + (
            compare(reference, soaked)
            if code == 0
            else [f"the last sweep failed: {last_words(soaked)}"]
        ),
        "undisturbed_seconds": undisturbed,
        "folder": str(work),
        "minutes": minutes,
        "seed": seed,
        "runs": runs,
        "run_minutes": run_minutes,
        "backend": backend,
    }


def record(result: dict) -> str:
    kills = result["kills"]
    verdict = (
        "every run's metrics.csv and eval.csv equal the undisturbed sweep's, cell for cell "
        "(wall times aside)"
        if not result["problems"]
        else "DIFFERENCES: " + "; ".join(result["problems"][:5])
    )
    backend = result["backend"]
    low, high = KILL_INTERVALS[backend]
    where = "local worker processes" if backend == "local" else "a local Ray instance"
    return (
        f"Measured {datetime.date.today()} on {platform.node()} ({platform.machine()}), "
        f"{where}: {result['runs']} runs of {result['run_minutes']:g} task-minutes, 2 at a "
        f"time, {result['minutes']:g} wall-minutes of kills every {low:g}-{high:g} s (fewer if "
        f"the sweep finished first); the undisturbed sweep took "
        f"{result['undisturbed_seconds']:.0f} s. `python benchmarks/soak.py --backend {backend} "
        f"--minutes {result['minutes']:g} --seed {result['seed']} --runs {result['runs']} "
        f"--run-minutes {result['run_minutes']:g}`.\n\n"
        f"| kill -9 of the sweep | kill -9 of a run | kill -9 of the group | Ctrl-C | result |\n"
        f"|---:|---:|---:|---:|---|\n"
        f"| {kills['sweep']} | {kills['run']} | {kills['group']} | {kills['ctrl-c']} "
        f"| {verdict} |"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=5.0, help="wall minutes of kills")
    parser.add_argument("--seed", type=int, default=0, help="of the kills' times and kinds")
    parser.add_argument("--runs", type=int, default=8, help="runs in the sweep")
    parser.add_argument("--run-minutes", type=float, default=2.0, help="task minutes per run")
    parser.add_argument("--backend", choices=("local", "ray"), default="local")
    parser.add_argument("--write", action="store_true", help="record in docs/experiments.md")
    args = parser.parse_args()
    block = "soak" if args.backend == "local" else "soak-ray"
    if args.write:
        sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "src"))
        from _docs import replace_block, require_blocks

        require_blocks("experiments.md", [block])
    result = soak(args.minutes, args.seed, args.runs, args.run_minutes, args.backend)
    text = record(result)
    print(text)
    if args.write:
        print(f"wrote {replace_block('experiments.md', block, text)}")
    return 0 if result["finished"] and not result["problems"] else 1


if __name__ == "__main__":
    sys.exit(main())
