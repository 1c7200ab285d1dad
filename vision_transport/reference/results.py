"""The figures the docs show, as data: ``results/<part>.json``, each made by the real CLI.

``python -m vision_transport.reference.results [--part NAME ...] [--force] [--list]``
(``make results``) runs every part whose file is missing or was made at a commit whose
``vision_transport/`` (``reference/`` aside) differs from HEAD's, so that committing
results, docs or this generator keeps them valid;
``--force`` reruns, ``--part`` picks, ``--list`` prints the parts with their estimated
durations. All of it takes about 3 h 15 min on the 2-core development machine, two hours
of which are ``layouts`` (the five timing parts about 12 min; estimates from measured runs
and the README's study times).

Each part runs ``python -m vision_transport ...`` in subprocesses (so it depends on the
command line only), into its work folder ``runs/results/<part>/``; long studies run with
``--resume``, and a finished command is not run again, so an interrupted part continues
where it stopped (the folder is cleared when the code changed, or with ``--force``). The
part then parses what the commands wrote and replaces ``results/<part>.json`` atomically:

``{"part", "title", "provenance": {"command", "commit", "dirty", "date", "machine",
"python", "wall_time_s"}, "tables": [{"name", "caption", "columns", "rows"}], "notes",
"data"}``: cells are strings or numbers rounded for display, ``data`` the raw figures.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from vision_transport.reference.results_parts import PARTS, Part, Step  # noqa: F401
from vision_transport.reference.results_tables import load_json

REPO = Path(__file__).resolve().parents[2]
RESULTS_DIR = Path("results")
WORK_DIR = Path("runs") / "results"
#: what "the code" is: uncommitted edits here make a result dirty
CODE_PATHS = ("vision_transport",)
#: the code a measurement depends on: a commit that changes it makes results stale
#: (reference/, this generator and the docs' renderers, runs nothing that is measured)
MEASURED_PATHS = ("vision_transport", ":(exclude)vision_transport/reference")
TIMING_NOTE = ("Wall-clock figures depend on the machine's load; the load averages at the "
               "start and end of the part are {load}.")


class ResultsError(RuntimeError):
    """A command of a part failed or wrote no output."""


# -- provenance ----------------------------------------------------------------------------

def _git(*args: str) -> str | None:
    """``git args`` in the repository; None if git fails (not a repo, unknown commit,
    or ``--quiet`` diffs that differ)."""
    try:
        out = subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True,
                             check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout.strip()


def head_commit() -> str:
    return _git("rev-parse", "--short", "HEAD") or "unknown"


def tree_dirty() -> bool:
    """Uncommitted (or untracked) changes under :data:`CODE_PATHS`; True when unknown."""
    status = _git("status", "--porcelain", "--", *CODE_PATHS)
    return status is None or status != ""


def same_code(a: str, b: str) -> bool:
    """Whether commits ``a`` and ``b`` hold the same :data:`MEASURED_PATHS`."""
    return (a == b != "unknown"
            or _git("diff", "--quiet", a, b, "--", *MEASURED_PATHS) is not None)


def _proc_field(path: str, key: str) -> str | None:
    try:
        for line in Path(path).read_text().splitlines():
            name, _, value = line.partition(":")
            if name.strip() == key:
                return value.strip()
    except OSError:
        pass
    return None


def machine() -> str:
    """``Linux x86_64, 2 cores, AMD EPYC, 23 GiB``."""
    cpu = _proc_field("/proc/cpuinfo", "model name") or platform.processor() or "unknown CPU"
    mem = _proc_field("/proc/meminfo", "MemTotal")
    gib = f", {round(int(mem.split()[0]) / 2**20)} GiB" if mem else ""
    return f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores, {cpu}{gib}"


def provenance(commands: list[str], commit: str, dirty: bool, wall_time_s: float
               ) -> dict[str, Any]:
    return {"command": " && ".join(commands), "commit": commit, "dirty": bool(dirty),
            "date": datetime.date.today().isoformat(), "machine": machine(),
            "python": platform.python_version(), "wall_time_s": round(wall_time_s, 1)}


def _clean(x: Any) -> Any:
    """NaN and infinities as null (strict JSON), recursively."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write ``obj`` to a temporary file beside ``path``, then rename it over ``path``:
    a reader sees the old file or the new one, never half of one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(json.dumps(_clean(obj), indent=2, ensure_ascii=False, allow_nan=False))
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # as open() would have made it, not mkstemp's 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise

# -- running -------------------------------------------------------------------------------

def stale_reason(path: Path, commit: str) -> str | None:
    """None if ``path`` holds a part made at code equal to ``commit``'s, else why not."""
    if not path.is_file():
        return "missing"
    try:
        made = load_json(path)["provenance"]["commit"]
    except (ValueError, KeyError, TypeError):
        return "unreadable"
    return None if same_code(made, commit) else f"made at {made}, the code differs"


def _subprocess(argv: list[str], stdout: bool) -> str:
    """Run ``python -m vision_transport argv``; its stdout if asked for."""
    proc = subprocess.run([sys.executable, "-m", "vision_transport", *argv],
                          stdout=subprocess.PIPE if stdout else None, text=True)
    if proc.returncode == 130:
        raise KeyboardInterrupt
    if proc.returncode != 0:
        raise ResultsError(f"`vision-transport {shlex.join(argv)}` exited with "
                           f"{proc.returncode}")
    return proc.stdout or ""


def _work_state(work: Path, commit: str, force: bool) -> dict[str, Any]:
    """The work folder's record (commit, dirty, accumulated wall time), cleared when the
    code changed since it was made or when forced."""
    path = work / "work.json"
    if not force and path.is_file():
        state = load_json(path)
        if same_code(state.get("commit", "unknown"), commit):
            return state
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    return {"commit": commit, "dirty": False, "wall_time_s": 0.0}


def _run_steps(part: Part, work: Path, state: dict[str, Any], runner) -> None:
    for step in part.steps:
        if step.finished(work):
            print(f"[results] {part.name}: {step.key} already done", file=sys.stderr)
            continue
        print(f"[results] {part.name}: {step.command(work)}", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        try:
            out = runner(step.argv(work), step.stdout)
            if step.stdout:
                write_json_atomic(step.output(work), json.loads(out))
        finally:
            state["wall_time_s"] += time.perf_counter() - t0
            write_json_atomic(work / "work.json", state)
        if not step.finished(work):
            raise ResultsError(f"{step.command(work)} wrote no {step.done}")


def run_part(part: Part, results_dir: Path = RESULTS_DIR, work_root: Path = WORK_DIR,
             force: bool = False, note: str = "", runner=None) -> dict[str, Any]:
    """Run (or continue) ``part``'s commands, parse them, write ``results/<part>.json``;
    ``runner(argv, stdout) -> stdout text`` runs one command (default: a subprocess)."""
    runner = runner or _subprocess
    commit = head_commit()
    work = work_root / part.name
    state = _work_state(work, commit, force)
    load0 = os.getloadavg()
    state["dirty"] = bool(state["dirty"] or tree_dirty())
    write_json_atomic(work / "work.json", state)
    _run_steps(part, work, state, runner)
    built = part.build(work)
    # edited, or measured code committed, while it ran: not ``commit``'s code alone
    dirty = state["dirty"] or tree_dirty() or _git("diff", "--quiet", commit, "--",
                                                   *MEASURED_PATHS) is None
    notes = [built.get("notes", "")]
    if part.timing:
        loads = [f"{a:.1f}" for a in (load0[0], os.getloadavg()[0])]
        notes += [note, TIMING_NOTE.format(load=" and ".join(loads))]
    doc = {"part": part.name, "title": part.title,
           "provenance": provenance([s.command(work) for s in part.steps], commit, dirty,
                                    state["wall_time_s"]),
           "tables": built["tables"], "notes": " ".join(n for n in notes if n),
           "data": built["data"]}
    write_json_atomic(results_dir / f"{part.name}.json", doc)
    return doc


def _duration(minutes: float) -> str:
    if minutes < 1:
        return f"{60 * minutes:.0f} s"
    return f"{minutes:.0f} min" if minutes < 60 else f"{minutes // 60:.0f} h {minutes % 60:.0f} min"


def _print_list(names: list[str], results_dir: Path) -> None:
    commit = head_commit()
    width = max(len(n) for n in [*names, "total"])
    for name in names:
        part = PARTS[name]
        status = stale_reason(results_dir / f"{name}.json", commit) or "up to date"
        print(f"{name:{width}s} {_duration(part.estimate_min):>12s}  {part.title} "
              f"[{status}]")
    total = sum(PARTS[n].estimate_min for n in names)
    print(f"{'total':{width}s} {_duration(total):>12s}  (estimated, 2 cores)")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m vision_transport.reference.results",
                                description=__doc__.splitlines()[0])
    p.add_argument("--part", action="append", choices=list(PARTS), metavar="NAME",
                   help=f"only these parts (repeatable): {', '.join(PARTS)}")
    p.add_argument("--force", action="store_true", help="rerun even if up to date")
    p.add_argument("--list", action="store_true", help="the parts and their durations")
    p.add_argument("--note", default="", help="a sentence for every timing part's notes, "
                   "e.g. 'Measured while other jobs shared the 2 cores.'")
    p.add_argument("--results-dir", type=Path, default=RESULTS_DIR)
    p.add_argument("--work-dir", type=Path, default=WORK_DIR)
    args = p.parse_args(argv)
    names = args.part or list(PARTS)
    if args.list:
        _print_list(names, args.results_dir)
        return 0
    failed = []
    for name in names:
        part = PARTS[name]
        path = args.results_dir / f"{name}.json"
        reason = "forced" if args.force else stale_reason(path, head_commit())
        if reason is None:
            print(f"[results] {name}: up to date, skipped", file=sys.stderr)
            continue
        print(f"[results] {name}: {reason}; about {_duration(part.estimate_min)}",
              file=sys.stderr)
        try:
            doc = run_part(part, args.results_dir, args.work_dir, args.force, args.note)
        except KeyboardInterrupt:
            print(f"[results] {name}: interrupted; run again to continue", file=sys.stderr)
            return 130
        except (ResultsError, OSError, ValueError, KeyError) as exc:
            print(f"[results] {name}: FAILED: {exc}", file=sys.stderr)
            failed.append(name)
            continue
        print(f"[results] {name}: wrote {path} in {doc['provenance']['wall_time_s']} s",
              file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
