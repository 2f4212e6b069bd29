"""Time the default study at a baseline checkout against this one, interleaved run by run.

    git worktree add --detach /tmp/study-base 0fbbb7b   # the commit before issue 15's speed work
    .venv/bin/python benchmarks/study.py /tmp/study-base [--rounds 3] [--full] [--jobs 1,2]

Without a checkout it makes that worktree itself (in a temporary folder, removed after the
run), and says so and stops where the repository does not hold the commit.

Each run is one ``meshlight.analysis.study.study(spec, out, jobs=N)`` in a fresh Python
process that imports meshlight from the checkout under test (PYTHONPATH; the baseline's
own code, workers included), into a new folder. The study is ``data/studies/default.toml``
with ``base = ["icosahedron"]`` (144 rows: levels 0-5 x normals x refined outline x
shading x reflection, in the default study's row order, so the per-worker caches meet the
same sequence of rows); ``--full`` runs all 408 rows of the default study. In every
round the runs go baseline / this checkout for each ``--jobs`` value, the order alternating
round by round, so both see the same machine load.

Per run: rows per second of wall time (from the ``study()`` call to the last finished row:
worker start-up and the spec included), rows per CPU-second (the CPU of the whole process
tree, the tables, charts and report included: the measure that survives a loaded machine
best), and the tail: seconds from the last finished row to the finished report. Then the
medians over the rounds, the per-round ratios this / baseline (median of the per-pair
ratios, and the ratio of the best runs) and jobs 2 / jobs 1 of each checkout, against issue
15's targets: rows/s at least 3x the baseline with --jobs 1, --jobs 2 at least 1.7x
--jobs 1. The first round also checks that both checkouts wrote the same study: every row's
values (timings and run columns aside; floats within 1e-12 relative, as the SBC's FFT
filtering sums in another order than the baseline's direct blurs) and every row image's
PNG bytes.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
TARGET_J1 = 3.0  # rows/s at --jobs 1 against the baseline
TARGET_J2 = 1.7  # rows/s at --jobs 2 against --jobs 1
BASELINE = "0fbbb7b"  # the commit before issue 15's speed work
CLOSE = 1e-12  # floats this close (relative) count as the same value

#: the child: run one study with the checkout on sys.path and print its times as JSON
_CHILD = r"""
import json, sys, time
t_start = time.perf_counter()
from meshlight.analysis.study import study
from meshlight.analysis.study_spec import StudySpec
from meshlight.scene.toml import read_toml
toml, out, jobs, full = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4] == "1"
data = read_toml(toml, "study file")
if not full:
    data["axes"]["base"] = ["icosahedron"]
t_call = time.perf_counter()
spec = StudySpec.from_dict(data, base_dir=toml.rsplit("/", 1)[0], source=toml)
done_at = []
def progress(done, total):
    done_at.append((done, total, time.perf_counter()))
result = study(spec, out, jobs=jobs, progress=progress)
t_end = time.perf_counter()
import meshlight
print(json.dumps({
    "rows": len(result.rows), "failed": len(result.failures), "module": meshlight.__file__,
    "t_import": t_call - t_start, "t_rows": done_at[-1][2] - t_call,
    "t_tail": t_end - done_at[-1][2],
}))
"""


def run_once(checkout: Path, out: Path, jobs: int, full: bool) -> dict:
    """One study run in a child process importing meshlight from ``checkout``; its times
    (s) and the CPU seconds (user + system) of its whole process tree (the workers are
    waited for by the child, so their CPU is in its rusage)."""
    env = dict(os.environ, PYTHONPATH=str(checkout))
    toml = checkout / "data" / "studies" / "default.toml"
    argv = [sys.executable, "-c", _CHILD, str(toml), str(out), str(jobs), "1" if full else "0"]
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, cwd=out.parent)
    stdout = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"study run at {checkout} (--jobs {jobs}) failed ({proc.returncode})")
    got = json.loads(stdout.decode().strip().splitlines()[-1])
    if not got["module"].startswith(str(checkout)):
        raise SystemExit(f"the run imported {got['module']}, not the checkout {checkout}")
    if got["failed"]:
        raise SystemExit(f"{got['failed']} rows failed at {checkout} (--jobs {jobs})")
    got["cpu"] = usage.ru_utime + usage.ru_stime
    return got


def same_study(a: Path, b: Path) -> str:
    """'identical', or what differs between two study folders' rows and row images.

    Rows are matched by their index in the study (with their parameters among the values
    compared), not by their ids: a row's id hashes its scene, and the hash changed once
    (Scene.identity instead of Scene.to_dict), so the baseline's ids are not this
    checkout's. A row image is named by its row's id: it is matched by the row's index too."""

    def rows(folder: Path) -> tuple[dict, dict]:
        table = json.loads((folder / "results.json").read_text())["rows"]
        drop = ("wall_s", "host", "pid", "id")
        values = {
            r["index"]: {k: v for k, v in r.items() if not k.startswith("time_") and k not in drop}
            for r in table
        }
        return values, {r["id"]: r["index"] for r in table}

    def images(folder: Path, index_of: dict) -> dict:
        """{(row index, the name after the id): PNG bytes} of the folder's row images
        (<id>.png, <id>-<name>.png; an id is hexadecimal, without a '-')."""
        found = {}
        for path in (folder / "images").glob("*.png"):
            rid, dash, rest = path.stem.partition("-")
            found[index_of.get(rid, rid), dash + rest] = path.read_bytes()
        return found

    (ra, ida), (rb, idb) = rows(a), rows(b)
    if ra.keys() != rb.keys():
        return f"different row indices ({len(ra.keys() ^ rb.keys())} not in both)"
    # the SBC filterings are sums in another order since the FFT (sbc.dog_filter): their
    # floats may differ in the last digits, so floats count as the same within CLOSE
    close, far, worst = 0, set(), 0.0
    for i in ra:
        for k, v in ra[i].items():
            w = rb[i].get(k)
            if v == w or (v != v and w != w):  # (the same, or NaN in both)
                continue
            if isinstance(v, float) and isinstance(w, float):
                rel = abs(v - w) / max(abs(v), abs(w))
                if rel <= CLOSE:
                    close, worst = close + 1, max(worst, rel)
                    continue
            far.add(k)
    if far:
        return f"rows differ (columns {sorted(far)[:6]})"
    ia, ib = images(a, ida), images(b, idb)
    if ia.keys() != ib.keys():
        return "different row image files"
    bad = [k for k in ia if ia[k] != ib[k]]
    values = (
        f"{close} values within {worst:.1e} (relative), the others identical"
        if close
        else "identical"
    )
    return f"values: {values}; row images: " + (
        f"{len(bad)} of {len(ia)} differ" if bad else f"all {len(ia)} identical"
    )


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("baseline", type=Path, nargs="?", help="checkout of the baseline commit")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--jobs", default="1,2", help="comma-separated --jobs values")
    p.add_argument("--full", action="store_true", help="all 408 rows of the default study")
    args = p.parse_args()
    if args.baseline is not None:
        return compare(args, args.baseline.resolve())
    with tempfile.TemporaryDirectory(prefix="study-base-") as tmp:
        base = Path(tmp) / "checkout"
        git = ["git", "-C", str(HERE), "worktree"]
        made = subprocess.run([*git, "add", "--detach", str(base), BASELINE], capture_output=True)
        if made.returncode != 0:
            print(f"no baseline: this repository cannot check out {BASELINE}; give a checkout")
            return 0
        try:
            return compare(args, base)
        finally:
            subprocess.run([*git, "remove", "--force", str(base)], capture_output=True)


def compare(args, baseline: Path) -> int:
    """Time the study at ``baseline`` against this checkout (see the module docstring)."""
    checkouts = {"baseline": baseline, "this": HERE}
    jobs_list = [int(j) for j in args.jobs.split(",")]
    runs: dict[tuple[str, int], list[dict]] = {(c, j): [] for c in checkouts for j in jobs_list}
    print(f"load average at start: {_load()} ({os.cpu_count()} cores)")
    with tempfile.TemporaryDirectory(prefix="study-bench-") as tmp:
        for r in range(args.rounds):
            order = list(checkouts) if r % 2 == 0 else list(checkouts)[::-1]
            for jobs in jobs_list:
                for name in order:
                    out = Path(tmp) / f"{name}-j{jobs}-r{r}"
                    got = run_once(checkouts[name], out, jobs, args.full)
                    runs[name, jobs].append(got)
                    print(
                        f"round {r} {name:8s} --jobs {jobs}: {got['rows']} rows in "
                        f"{got['t_rows']:.1f} s, cpu {got['cpu']:.1f} s, tail "
                        f"{got['t_tail']:.1f} s (load {_load()})",
                        flush=True,
                    )
            if r == 0:
                for jobs in jobs_list:
                    a, b = (Path(tmp) / f"{n}-j{jobs}-r0" for n in checkouts)
                    print(f"--jobs {jobs}: baseline and this study: {same_study(a, b)}")
    report(runs, jobs_list)
    print(f"load average at end: {_load()}")
    return 0


def _rates(runs: list[dict]) -> tuple[list[float], list[float]]:
    """Rows per wall second (to the last row) and rows per CPU-second, run by run."""
    return [g["rows"] / g["t_rows"] for g in runs], [g["rows"] / g["cpu"] for g in runs]


def _ratio(num: list[float], den: list[float]) -> str:
    """Median of the per-pair ratios / ratio of the best values."""
    pairs = [a / b for a, b in zip(num, den, strict=True)]
    return f"{statistics.median(pairs):5.2f} / {max(num) / max(den):5.2f}"


def report(runs: dict, jobs_list: list[int]) -> None:
    print(f"\n{'run':18s} {'rows/s wall':>12s} {'rows/CPU-s':>11s} {'tail s':>7s}  (medians)")
    for (name, jobs), got in runs.items():
        wall, cpu = _rates(got)
        tail = statistics.median(g["t_tail"] for g in got)
        label = f"{name} --jobs {jobs}"
        print(f"{label:18s} {statistics.median(wall):12.2f} {statistics.median(cpu):11.2f} "
              f"{tail:7.2f}")  # fmt: skip
    print("\nratios: median of the per-round ratios / ratio of the best runs")
    for jobs in jobs_list:
        wall_b, cpu_b = _rates(runs["baseline", jobs])
        wall_t, cpu_t = _rates(runs["this", jobs])
        target = f"  (target >= {TARGET_J1:g} wall)" if jobs == 1 else ""
        print(f"this / baseline --jobs {jobs}: wall {_ratio(wall_t, wall_b)}, "
              f"CPU {_ratio(cpu_t, cpu_b)}{target}")  # fmt: skip
    if 1 in jobs_list and 2 in jobs_list:
        for name in ("baseline", "this"):
            w1, _ = _rates(runs[name, 1])
            w2, _ = _rates(runs[name, 2])
            print(f"{name} --jobs 2 / --jobs 1 wall: {_ratio(w2, w1)}  (target >= {TARGET_J2:g})")


if __name__ == "__main__":
    sys.exit(main())
