"""The studies service: a batch of runs on an execution backend, with resume.

A :class:`RunTask` is one run (scenario spec + ``--set`` overrides -> run directory; the
seed is the ``scenario.seed`` override). :class:`Batch` executes tasks on a
:class:`Backend`:

- local (default): ``jobs = 1`` runs in this process, ``jobs = N`` in N worker
  processes (``concurrent.futures``, spawned so no PyBullet client is inherited; a
  script that runs a batch with ``jobs > 1`` therefore needs the
  ``if __name__ == "__main__":`` guard);
- Dask distributed: ``scheduler = "tcp://HOST:8786"`` for an existing cluster, or
  ``dask_workers = N`` for a LocalCluster of N single-threaded worker processes started
  here. Workers must see the run directories at the same paths (a shared file system).

Resume: a task whose run directory holds a ``summary.json`` and a ``scenario.toml``
equal to the resolved scenario's :func:`~vision_transport.config.dump_toml` is not run
again; its summary is read back (unless the batch's ``accept`` refuses that summary, e.g.
one written before a figure the study needs existed: then it is run again). Interrupting
a batch therefore loses only the runs that were in flight: on KeyboardInterrupt or
:class:`~vision_transport.errors.Terminated` (SIGTERM in the CLI) the batch stops its
local workers' runs (each worker raises the same in its run, whose run directory cleans
up), cancels the rest, removes any ``.partial`` left in the unfinished tasks' run
directories (a Dask worker's run is killed with its cluster), and re-raises; no
unfinished run has a ``summary.json``, so none is mistaken for a finished one. Every
task is resolved (scenario loaded, overrides checked) before any run starts, so bad input
fails fast. Sweeps, tunes, the layout benchmark and the fault table all run through
:func:`run_batch` or :class:`Batch`.

Dask is the optional extra ``studies`` (``pip install vision-transport[studies]``); a
missing extra is a :class:`~vision_transport.errors.ConfigError` naming it.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vision_transport.config import load_scenario
from vision_transport.errors import ConfigError, Terminated, VisionTransportError
from vision_transport.eval.rundir.writer import PARTIAL_SUFFIX
from vision_transport.studies.tasks import (  # noqa: F401  (re-exported: the studies' API)
    PRE_PLANT_NOTE,
    RunResult,
    RunTask,
    check_tasks,
    finished_summary,
    require_new_study,
    resolved_text,
)

#: A measure: (summary, run directory) -> extra figures, computed where the run ran
#: (and again here for a resumed run). Must be a module-level function (it is pickled).
Measure = Callable[[dict[str, Any], Path], dict[str, Any]]

EXTRA_HINT = "pip install vision-transport[studies]"


def require_extra(module: str, feature: str) -> Any:
    """Import ``module`` of the optional extra ``studies`` or raise a one-line error.

    Raises:
        ConfigError: the module is not installed (names the extra to install).
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ConfigError("<environment>", "", f"{feature} needs the optional extra "
                          f"'studies' (module {module!r} is missing): {EXTRA_HINT}") from None


@dataclass(frozen=True)
class Backend:
    """Where runs execute: ``jobs`` local processes (1: this process), or Dask at
    ``scheduler`` (an address), or a Dask LocalCluster of ``dask_workers`` processes."""

    jobs: int = 1
    scheduler: str | None = None
    dask_workers: int = 0

    def __post_init__(self) -> None:
        if self.jobs < 1:
            raise ConfigError("<cli>", "jobs", f"must be >= 1, got {self.jobs}")
        if self.dask_workers < 0:
            raise ConfigError("<cli>", "dask-workers", f"must be >= 0, got {self.dask_workers}")
        if self.scheduler and self.dask_workers:
            raise ConfigError("<cli>", "scheduler", "give --scheduler or --dask-workers, not both")

    @property
    def uses_dask(self) -> bool:
        return bool(self.scheduler) or self.dask_workers > 0

    @property
    def parallelism(self) -> int:
        """Runs worth keeping in flight (a guess for an external scheduler: 4)."""
        if self.dask_workers:
            return self.dask_workers
        return 4 if self.scheduler else self.jobs

    def check(self) -> Backend:
        """Raise the missing-extra error now (before a study writes anything) if this
        backend needs Dask and it is not installed; returns self."""
        if self.uses_dask:
            require_extra("distributed", "the Dask backend")
        return self

    def describe(self) -> str:
        if self.scheduler:
            return f"dask scheduler {self.scheduler}"
        if self.dask_workers:
            return f"dask LocalCluster, {self.dask_workers} workers"
        return f"local, {self.jobs} process{'es' if self.jobs > 1 else ''}"


def execute_task(task: RunTask, measure: Measure | None = None, plots: bool = False,
                 record_timing: bool = False) -> RunResult:
    """Run one task (the worker side; module-level so it pickles). The summary comes
    back as summary.json holds it (NaN as None), as a resumed run reads it back."""
    from vision_transport.eval.rundir.writer import json_safe
    from vision_transport.studies.run import run_scenario

    sc = load_scenario(task.spec, list(task.overrides))
    summary, run_dir = run_scenario(sc, Path(task.run_dir), plots=plots,
                                    record_timing=record_timing)
    summary = json_safe(summary)
    extra = measure(summary, run_dir) if measure is not None else {}
    return RunResult(task, summary, extra, resumed=False)


# ---------------------------------------------------------------------------------------
# Executors: submit(fn, *args) -> future; first_done(futures) -> the finished ones.


class _Deferred:
    """A call run when its result is first asked for (the in-process backend)."""

    def __init__(self, fn: Callable, args: tuple) -> None:
        self._call = (fn, args)
        self._done = False
        self._value: Any = None
        self._error: BaseException | None = None

    def done(self) -> bool:
        return self._done

    def run(self) -> None:
        fn, args = self._call
        try:
            self._value = fn(*args)
        except Exception as exc:  # noqa: BLE001 - re-raised by result()
            self._error = exc
        self._done = True

    def result(self) -> Any:
        if not self._done:
            self.run()
        if self._error is not None:
            raise self._error
        return self._value

    def cancel(self) -> bool:
        return not self._done


class _SerialExecutor:
    def submit(self, fn: Callable, *args: Any) -> _Deferred:
        return _Deferred(fn, args)

    def first_done(self, futures: Sequence[_Deferred]) -> list[_Deferred]:
        done = [f for f in futures if f.done()]
        if not done and futures:
            futures[0].run()
            done = [futures[0]]
        return done

    def interrupt(self) -> None:
        pass  # the run was in this process: the interrupt is already unwinding it

    def close(self) -> None:
        pass


#: A local worker process's state: whether it is in a run, and the first SIGINT/SIGTERM.
_WORKER = {"busy": False, "signal": 0}


def _worker_signal(signum: int, frame: object) -> None:
    """A local worker's SIGINT/SIGTERM: the first one raises KeyboardInterrupt/Terminated
    in the run it is in (which then cleans up its run directory); idle, or after the
    first, nothing (an idle worker must not die with a traceback; it exits when the pool
    shuts down)."""
    if _WORKER["signal"]:
        return
    _WORKER["signal"] = signum
    if _WORKER["busy"]:
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _worker_init() -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _worker_signal)


def _in_worker(fn: Callable, *args: Any) -> Any:
    """Run ``fn`` in a local worker; none starts after the worker got a signal."""
    _WORKER["busy"] = True
    try:
        if _WORKER["signal"]:
            raise Terminated() if _WORKER["signal"] == signal.SIGTERM else KeyboardInterrupt()
        return fn(*args)
    finally:
        _WORKER["busy"] = False


class _ProcessExecutor:
    def __init__(self, jobs: int) -> None:
        self._pool = ProcessPoolExecutor(max_workers=jobs,
                                         mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_worker_init)

    def submit(self, fn: Callable, *args: Any) -> Any:
        return self._pool.submit(_in_worker, fn, *args)

    def first_done(self, futures: Sequence[Any]) -> list[Any]:
        done, _ = wait(list(futures), return_when=FIRST_COMPLETED)
        return list(done)

    def interrupt(self) -> None:
        """Stop the runs in flight: SIGTERM to every worker (a no-op for one that already
        got the terminal's SIGINT); each raises in its run, which cleans up."""
        for pid in list(getattr(self._pool, "_processes", None) or {}):  # pid -> Process
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGTERM)

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def _sigint_ignored() -> Any:
    """SIGINT ignored within (in the main thread; processes started meanwhile inherit it)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_DFL if old is None else old)


class _DaskExecutor:
    def __init__(self, backend: Backend) -> None:
        distributed = require_extra("distributed", "the Dask backend")
        self._distributed = distributed
        self._cluster = None
        if backend.scheduler:
            self._client = distributed.Client(backend.scheduler)
        else:
            # The workers start with SIGINT ignored: a terminal's Ctrl-C reaches this
            # process only, which then closes the cluster (Dask's own workers would print
            # a traceback each).
            with _sigint_ignored():
                self._cluster = distributed.LocalCluster(
                    n_workers=backend.dask_workers, threads_per_worker=1, processes=True,
                    dashboard_address=None, silence_logs=40)
            self._client = distributed.Client(self._cluster)

    def submit(self, fn: Callable, *args: Any) -> Any:
        return self._client.submit(fn, *args, pure=False)

    def first_done(self, futures: Sequence[Any]) -> list[Any]:
        done, _ = self._distributed.wait(list(futures), return_when="FIRST_COMPLETED")
        return list(done)

    def interrupt(self) -> None:
        pass  # close() stops the cluster (and its runs); a remote one keeps its own

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def _executor(backend: Backend) -> Any:
    if backend.uses_dask:
        return _DaskExecutor(backend)
    if backend.jobs > 1:
        return _ProcessExecutor(backend.jobs)
    return _SerialExecutor()


class Batch:
    """An open backend: :meth:`submit` tasks, :meth:`wait` for the next ones to finish.

    Use as a context manager (it shuts the workers down)::

        with Batch(Backend(jobs=2), measure=my_measure) as batch:
            tickets = [batch.submit(t) for t in tasks]
            while batch.pending:
                for ticket, result in batch.wait():
                    ...

    Args:
        backend: where the runs execute.
        measure: extra figures per run (see :data:`Measure`).
        plots: write each run's ``plots/``. record_timing: fill camera.csv's wall-clock
            columns (False keeps run directories byte-identical for a seed).
        accept: a finished run's stored summary -> whether to read it back (default:
            always); a refused one is run again.
    """

    def __init__(self, backend: Backend, measure: Measure | None = None, plots: bool = False,
                 record_timing: bool = False,
                 accept: Callable[[dict[str, Any]], bool] | None = None) -> None:
        self.backend = backend
        self._measure = measure
        self._accept = accept
        self._opts = (plots, record_timing)
        self._exec = _executor(backend)
        self._pending: dict[Any, tuple[int, RunTask]] = {}
        self._ready: list[tuple[int, RunResult]] = []
        self._next = 0

    def __enter__(self) -> Batch:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        # An interrupt (KeyboardInterrupt, Terminated) is not an Exception.
        self.close(interrupted=exc_type is not None and not issubclass(exc_type, Exception))

    def close(self, interrupted: bool = False) -> None:
        """Cancel what has not started and shut the workers down; ``interrupted``: stop
        the runs in flight too and remove the partial logs of every unfinished task."""
        unfinished = [task.run_dir for _, task in self._pending.values()]
        for fut in self._pending:
            fut.cancel()
        self._pending.clear()
        if interrupted:
            self._exec.interrupt()
        self._exec.close()
        if interrupted:
            for run_dir in unfinished:
                for partial in Path(run_dir).glob("*" + PARTIAL_SUFFIX):
                    with contextlib.suppress(OSError):
                        partial.unlink()

    @property
    def pending(self) -> int:
        """Tasks submitted whose results :meth:`wait` has not returned yet."""
        return len(self._pending) + len(self._ready)

    def submit(self, task: RunTask, scenario_text: str | None = None) -> int:
        """Queue ``task`` (or read it back if finished); returns its ticket (0, 1, ...).

        Raises:
            ConfigError: the task's scenario or overrides are bad.
        """
        text = resolved_text(task) if scenario_text is None else scenario_text
        ticket, self._next = self._next, self._next + 1
        summary = finished_summary(task.run_dir, text)
        if summary is not None and (self._accept is None or self._accept(summary)):
            extra = self._measure(summary, Path(task.run_dir)) if self._measure else {}
            self._ready.append((ticket, RunResult(task, summary, extra, resumed=True)))
        else:
            fut = self._exec.submit(execute_task, task, self._measure, *self._opts)
            self._pending[fut] = (ticket, task)
        return ticket

    def wait(self) -> list[tuple[int, RunResult]]:
        """Block until at least one task is finished; return every finished one as
        (ticket, result).

        Raises:
            VisionTransportError: a run failed (naming its run directory).
        """
        if self._ready:
            out, self._ready = self._ready, []
            return out
        if not self._pending:
            return []
        out = []
        for fut in self._exec.first_done(list(self._pending)):
            ticket, task = self._pending.pop(fut)
            try:
                out.append((ticket, fut.result()))
            except Exception as exc:
                raise VisionTransportError(
                    f"{task.label or task.run_dir}: run failed: {exc}") from exc
        return out


def run_batch(tasks: Iterable[RunTask], backend: Backend | None = None,
              measure: Measure | None = None,
              objective: Callable[[RunResult], float] | None = None,
              progress: bool = True, desc: str = "runs",
              accept: Callable[[dict[str, Any]], bool] | None = None) -> list[RunResult]:
    """Execute ``tasks`` on ``backend``; results in input order.

    Args:
        tasks: the runs. backend: default local, one process.
        measure: extra figures per run, computed on the worker.
        objective: lower is better; the progress bar shows the best so far.
        progress: a tqdm bar over runs on stderr.
        desc: the bar's label.
        accept: which stored summaries to read back (see :class:`Batch`).

    Raises:
        ConfigError: a task's scenario or overrides are bad (before anything runs).
        VisionTransportError: a run failed.
    """
    from tqdm import tqdm

    tasks = list(tasks)
    texts = [resolved_text(t) for t in tasks]  # fail fast on bad input
    results: list[RunResult | None] = [None] * len(tasks)
    best, resumed = math.inf, 0
    with Batch(backend or Backend(), measure, accept=accept) as batch, \
            tqdm(total=len(tasks), desc=desc, unit="run", file=sys.stderr,
                 disable=not progress, dynamic_ncols=True) as bar:
        for task, text in zip(tasks, texts, strict=True):
            batch.submit(task, text)
        while batch.pending:
            for ticket, result in batch.wait():
                results[ticket] = result
                resumed += result.resumed
                if objective is not None:
                    value = objective(result)
                    if math.isfinite(value):
                        best = min(best, value)
                    bar.set_postfix(best=f"{best:.4g}", resumed=resumed, refresh=False)
                bar.update(1)
    return [r for r in results if r is not None]
