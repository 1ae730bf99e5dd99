"""One runner for every sweep of (configuration, seed) runs: local processes or a Dask cluster.

An experiment is a function ``fn(config: dict, seed: int) -> dict`` of JSON-able numbers,
named by a ``"module:function"`` string (or ``"path/to/script.py:function"``, see
:func:`fn_name`) so that any worker process, on this machine or another, can import it.
A sweep is a list of :class:`Run` (a unique name, the function, its configuration, its
seed), and :func:`run_sweep` runs it:

* ``jobs=N`` (``--jobs N``, the default with N = 1): on this machine, **one fresh child
  interpreter per run**, at most N alive. A run that kills its own process (``os._exit``, a
  segfault, the kernel's OOM killer, SIGKILL) then fails alone and is reported with the
  child's exit code; a ``concurrent.futures.ProcessPoolExecutor`` would instead mark the
  whole pool broken (``BrokenProcessPool``) and fail every run still queued. A fresh
  interpreter per run also means no state leaks from one run to the next, and it lets the
  child's thread settings be put in its environment *before* numpy or torch is imported,
  which is when BLAS sizes its thread pool. The start-up cost (~0.1 s) is nothing next to
  a run of an experiment. The children are started with ``subprocess`` rather than
  ``multiprocessing`` so they do not re-import the parent's ``__main__`` script, and each
  child exits by itself if the sweep process dies, so no orphan keeps burning a core.
* ``executor=`` any ``concurrent.futures.Executor``: every run is submitted to it as
  ``_timed_call(run_dict, threads)`` and whatever the executor raises for a run is that
  run's failure. This is how the runner stays free of a scheduler of its own: queueing,
  placement and retries are the executor's business.
* ``scheduler="tcp://host:8786"`` (``--scheduler ADDRESS``): the executor of a Dask
  distributed cluster, ``distributed.Client(address).get_executor()``, so the same command
  spreads over many machines (each needs this package and the run functions installed;
  results come back to this process, no shared file system is needed).
  ``scheduler="local"`` starts a ``distributed.LocalCluster`` of ``jobs`` single-threaded
  worker processes, on 127.0.0.1 with TLS credentials of its own, so no other user of the
  machine can connect to it (a Dask scheduler runs code for whoever does); a remote
  scheduler's address without ``tls://`` gets a warning saying so (a ``tls://`` one takes
  its credentials from Dask's configuration). Dask is an optional extra (``pip install
  "dyna_robot[sweep]"``): it is imported only here, and a clear ImportError says how to
  install it.

Whatever runs them, the results are the same numbers: the worker round-trips each
result through JSON before returning it, and the sweep process writes it to
``results_dir/<name>.json`` (``{"name", "fn", "config", "seed", "result", "seconds"}``,
atomically: a temporary file, then ``os.replace``) as soon as that run finishes. So:

* ``resume=True`` (``--resume``) loads every run whose file is there with the same fn,
  configuration and seed and runs only the missing (or failed) ones; a file for the same
  name with a different fn/config/seed is an error, never silently reused.
* ``resume=False`` is a **fresh start**: the old result (and failure) files of the runs in
  this sweep are deleted before anything runs (one stderr line says how many). Files of
  runs that are not in the sweep are left alone.
* :func:`load_results` returns whatever has finished so far, so a figure can be drawn
  from a sweep that is still running, or was cut short, showing its seed count.

A failed run (an exception, a dead worker process, a function that cannot be imported)
is reported on stderr with its configuration and seed, its error text is kept in
:attr:`SweepResult.failed` and in ``results_dir/<name>.failed.txt``, and the sweep goes
on with the others; :attr:`SweepResult.exit_code` is 1 when anything failed.

Progress for the whole sweep is one stderr line per change, e.g.
``[sweep] 3/8 finished, 2 running, 1 failed, 41 s``. For local processes "running" is
exact; with an external executor or Dask it counts the runs submitted and not finished,
because a concurrent.futures future does not reliably say when its call starts.

Threads: each run sets OMP_NUM_THREADS, MKL_NUM_THREADS, OPENBLAS_NUM_THREADS (and the
numexpr/Accelerate equivalents) to ``threads_per_run`` (default 1, so N workers on N cores
do not oversubscribe them) and, once the run's module is imported, calls
``torch.set_num_threads`` if that module brought torch in (a torch imported later, inside
the run, reads the variables). ``threads_per_run=None`` leaves the settings alone.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import importlib
import importlib.util
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

from ..store.no_follow import open_new
from .user_errors import describe, one_line, rebuild

THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                    "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")
RECORD_KEYS = ("name", "fn", "config", "seed", "result", "seconds")
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.,=+-]{0,199}")
_INSTALL_HINT = ('Dask is an optional extra of dyna_robot: pip install "dyna_robot[sweep]" '
                 '(or pip install "dask[distributed]")')


@dataclass(frozen=True)
class Run:
    """One (configuration, seed) of a sweep."""

    name: str  # unique, file-name safe key, e.g. "mbpo-seed0"
    fn: str  # "module:function" (or "path/to/script.py:function"), imported in the worker
    config: dict  # JSON-able settings
    seed: int


@dataclass
class SweepResult:
    results: dict[str, dict] = field(default_factory=dict)  # name -> fn's returned dict
    failed: dict[str, str] = field(default_factory=dict)  # name -> error text
    seconds: float = 0.0  # wall time of the sweep
    # name -> a failure a user caused (a damaged file, a full disk, a diverging setting), as
    # ``user_errors.describe`` gives it: ``error(name)`` raises it again as its own class
    user_errors: dict[str, dict] = field(default_factory=dict)

    def error(self, name: str) -> BaseException:
        """The user-caused failure of run ``name``, its message naming the run."""
        return rebuild(self.user_errors[name], prefix=f"run {name}: ")

    @property
    def ok(self) -> bool:
        return not self.failed

    @property
    def exit_code(self) -> int:
        return 0 if self.ok else 1


# ---------------------------------------------------------------------------------------
# The worker side: what runs in the child process, the Dask worker or the executor.


def fn_name(fn: Callable) -> str:
    """The ``"module:function"`` string of a module-level function, for :class:`Run`.

    A function of a script run as ``python experiments/x.py`` lives in ``__main__``, which
    a worker cannot import by that name, so it is named by the script's path instead.
    """
    module, qualname = fn.__module__, fn.__qualname__
    if "." in qualname:
        raise ValueError(f"{qualname} is not a module-level function; a worker cannot "
                         "import it by name")
    if module == "__main__" or module.startswith("dyna_robot_experiments."):
        # Scripts loaded by file (`python x.py`, or the experiment registry) are named by
        # their path, which every worker with the same checkout can load.
        path = getattr(sys.modules.get(module), "__file__", None)
        if path is None:
            raise ValueError(f"cannot tell which file defines {qualname}")
        return f"{Path(path).resolve()}:{qualname}"
    return f"{module}:{qualname}"


def _load_fn(spec: str) -> Callable:
    module_name, sep, attr = spec.rpartition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"fn must be 'module:function' or 'path/to/file.py:function', "
                         f"got {spec!r}")
    if module_name.endswith(".py"):
        path = Path(module_name).resolve()
        if not path.is_file():
            raise ImportError(f"fn {spec!r}: no file {path}")
        # The registry's naming, so that a script's dataclasses find their module.
        name = f"dyna_robot_experiments.{path.stem}"
        module = sys.modules.get(name)
        if getattr(module, "__file__", None) != str(path):
            file_spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(file_spec)
            sys.modules[name] = module
            file_spec.loader.exec_module(module)
    else:
        try:
            module = importlib.import_module(module_name)
        except ImportError as e:
            raise ImportError(f"fn {spec!r}: cannot import module {module_name!r}: {e}") from e
    try:
        fn = getattr(module, attr)
    except AttributeError:
        raise AttributeError(f"fn {spec!r}: module {module_name!r} has no {attr!r}") from None
    if not callable(fn):
        raise TypeError(f"fn {spec!r} is not callable")
    return fn


def _set_threads(threads: int | None) -> None:
    """Limit BLAS/OpenMP (and torch, if loaded) to `threads` threads in this process."""
    if threads is None:
        return
    for var in THREAD_VARIABLES:  # read by BLAS and OpenMP when they load
        os.environ[var] = str(threads)
    try:  # a BLAS already loaded (a long-lived Dask worker) ignores the variables
        from threadpoolctl import threadpool_limits
        threadpool_limits(threads)
    except ImportError:
        pass


def _set_torch_threads(threads: int | None) -> None:
    # Only a torch that is already imported: importing torch (~1-2 s) for a numpy-only run
    # would be pure overhead, and a torch imported later reads OMP_NUM_THREADS itself.
    if threads is not None and "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)


def _call(run: dict, threads: int | None = 1) -> dict:
    """The worker entry: thread settings, import ``run["fn"]``, call it, return its dict.

    The result goes through JSON here, in the worker, so every executor hands back exactly
    what the results file will hold (tuples become lists, numpy floats become floats).
    It changes process-wide settings, so it belongs in a worker process; with a thread
    pool executor pass ``threads_per_run=None``.
    """
    _set_threads(threads)
    fn = _load_fn(run["fn"])
    _set_torch_threads(threads)
    result = fn(dict(run["config"]), int(run["seed"]))
    if not isinstance(result, dict):
        raise TypeError(f"{run['fn']} returned {type(result).__name__}, not a dict")
    return json.loads(json.dumps(result))


def _timed_call(run: dict, threads: int | None = 1) -> dict:
    """:func:`_call`, with its time measured where it ran (not counting any queueing)."""
    t0 = time.perf_counter()
    result = _call(run, threads)
    return {"result": result, "seconds": time.perf_counter() - t0}


def _exit_if_orphaned(parent_pid: int) -> None:
    # A sweep process killed with SIGKILL cannot stop its children; they notice that they
    # were re-parented and leave, instead of finishing a run nobody will collect.
    def watch():
        while True:
            time.sleep(0.5)
            if os.getppid() != parent_pid:
                os._exit(70)

    threading.Thread(target=watch, daemon=True, name="sweep-orphan-watch").start()


def _worker_main(argv: list[str]) -> None:
    """Entry of a local child: read the job file, run, write the outcome file."""
    job_path, out_path = argv
    job = json.loads(Path(job_path).read_text())
    _exit_if_orphaned(job["parent_pid"])
    try:
        outcome = {"ok": True, **_timed_call(job["run"], job["threads"])}
    except BaseException as err:  # SystemExit and KeyboardInterrupt too: say what stopped it
        outcome = {"ok": False, "error": traceback.format_exc(), "user_error": describe(err)}
    _write_json_atomic(Path(out_path), outcome)


# What a child interpreter runs: the parent's sys.path first, so it finds dyna_robot and the
# run's module exactly where the parent does (a script's folder, an uninstalled checkout).
_BOOT = ("import json, sys; sys.path[:0] = json.load(open(sys.argv[1]))['sys_path']; "
         "from dyna_robot.infra.sweep import _worker_main; _worker_main(sys.argv[1:])")


# ---------------------------------------------------------------------------------------
# The local processes: one child interpreter per run, at most `jobs` at a time.


class _RunFailed(Exception):
    """A local run's failure, carrying the text to report (the child's traceback) and, for
    an error a user caused, its description (``user_errors.describe``)."""

    def __init__(self, text: str, user_error: dict | None = None):
        super().__init__(text)
        self.user_error = user_error


def _describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f"worker process died (exit code {code}, {signal.Signals(-code).name})"
        except ValueError:
            pass
    return f"worker process died (exit code {code})"


class _LocalProcesses:
    """Start one child per run from `jobs` threads, each waiting on its child.

    The threads only wait (no CPU); the thread pool's queue is what keeps at most `jobs`
    children alive, and each child's fate is its own run's.
    """

    def __init__(self, jobs: int, threads: int | None):
        self._pool = cf.ThreadPoolExecutor(jobs, thread_name_prefix="sweep-local")
        self._threads = threads
        self._tmp = tempfile.TemporaryDirectory(prefix="dyna-sweep-")
        self._lock = threading.Lock()
        self._children: set[subprocess.Popen] = set()
        self._closing = False
        self._sys_path = [os.path.abspath(p) if p else os.getcwd() for p in sys.path]
        self._env = dict(os.environ)
        if threads is not None:
            self._env.update({var: str(threads) for var in THREAD_VARIABLES})

    def submit(self, run: dict) -> cf.Future:
        return self._pool.submit(self._run_child, run)

    def _run_child(self, run: dict) -> dict:
        job = Path(self._tmp.name) / f"{run['name']}.job.json"
        out = Path(self._tmp.name) / f"{run['name']}.out.json"
        job.write_text(json.dumps({"run": run, "threads": self._threads,
                                   "sys_path": self._sys_path, "parent_pid": os.getpid()}))
        with self._lock:  # no new child once close() has started killing them
            if self._closing:
                raise _RunFailed("sweep interrupted before this run started")
            child = subprocess.Popen([sys.executable, "-c", _BOOT, str(job), str(out)],
                                     env=self._env, stdin=subprocess.DEVNULL)
            self._children.add(child)
        try:
            code = child.wait()
        finally:
            with self._lock:
                self._children.discard(child)
        if not out.exists():  # os._exit, a signal, the OOM killer: no outcome written
            raise _RunFailed(_describe_exit(code))
        outcome = json.loads(out.read_text())
        if not outcome["ok"]:
            raise _RunFailed(outcome["error"], outcome.get("user_error"))
        return {"result": outcome["result"], "seconds": outcome["seconds"]}

    def close(self) -> None:
        with self._lock:
            self._closing = True
            children = list(self._children)
        for child in children:  # only after an interruption: normally none is left
            child.kill()
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._tmp.cleanup()


# ---------------------------------------------------------------------------------------
# The results folder.


def _write_json_atomic(path: Path, data: dict) -> None:
    # Write beside the target and rename: a reader (or a resumed sweep) sees the old file or
    # the whole new one, never half of it, even if this process is killed mid-write.
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    with os.fdopen(open_new(tmp), "w") as f:  # a new file, never through a planted link
        f.write(json.dumps(data, indent=1))
    os.replace(tmp, path)


def _normalised(config: dict) -> dict:
    return json.loads(json.dumps(config))


def _result_path(results_dir: Path, name: str) -> Path:
    return results_dir / f"{name}.json"


def _failure_path(results_dir: Path, name: str) -> Path:
    return results_dir / f"{name}.failed.txt"


def _read_record(path: Path) -> dict | None:
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or not all(k in record for k in RECORD_KEYS):
        return None  # some other JSON file in the folder
    return record


def load_records(results_dir: str | Path) -> dict[str, dict]:
    """name -> the whole saved record (name, fn, config, seed, result, seconds)."""
    records = {}
    for path in sorted(Path(results_dir).glob("*.json")):
        record = _read_record(path)
        if record is not None and path.stem == record["name"]:
            records[record["name"]] = record
    return records


def load_results(results_dir: str | Path) -> dict[str, dict]:
    """name -> result of every run finished so far in `results_dir` (sweep still running,
    interrupted or done): what a figure is drawn from."""
    return {name: record["result"] for name, record in load_records(results_dir).items()}


# ---------------------------------------------------------------------------------------
# The sweep.


class _Progress:
    def __init__(self, total: int, enabled: bool, t0: float):
        self.total, self.enabled, self.t0 = total, enabled, t0
        self._last = None

    def say(self, text: str) -> None:
        if self.enabled:
            print(f"[sweep] {text}", file=sys.stderr, flush=True)

    def update(self, finished: int, running: int, failed: int) -> None:
        state = (finished, running, failed)
        if state != self._last:  # one line per change, not per tick
            self._last = state
            self.say(f"{finished}/{self.total} finished, {running} running, {failed} failed, "
                     f"{time.perf_counter() - self.t0:.0f} s")


def _check_runs(runs: list[Run]) -> None:
    seen = set()
    for run in runs:
        if not isinstance(run, Run):
            raise TypeError(f"a sweep is a list of Run, got {type(run).__name__}")
        if not isinstance(run.name, str) or not _NAME.fullmatch(run.name):
            raise ValueError(f"run name {run.name!r} is not a file-name safe key (letters, "
                             "digits and _ . , = + -, at most 200 characters)")
        if run.name in seen:
            raise ValueError(f"duplicate run name {run.name!r}")
        seen.add(run.name)
        if not isinstance(run.seed, int) or isinstance(run.seed, bool):
            raise ValueError(f"run {run.name!r}: seed must be an int, got {run.seed!r}")
        try:
            json.dumps(run.config)
        except (TypeError, ValueError) as e:
            raise ValueError(f"run {run.name!r}: config is not JSON-able: {e}") from None


def _same_run(record: dict, run: Run, same_config=None) -> bool:
    """The saved record is this run: same fn, seed and configuration (``same_config``
    decides the last where the caller knows more, e.g. settings added since)."""
    mine = _normalised(run.config)
    same = (lambda saved, new: saved == new) if same_config is None else same_config
    return record["fn"] == run.fn and record["seed"] == run.seed and same(record["config"], mine)


def _plan(runs: list[Run], results_dir: Path, resume: bool,
          progress: _Progress, same_config=None) -> tuple[dict[str, dict], list[Run]]:
    """Which runs are done already (resume) and which to run; a fresh start clears files."""
    done, todo = {}, []
    for run in runs:
        path = _result_path(results_dir, run.name)
        if resume and path.exists():
            record = _read_record(path)
            if record is None:
                warnings.warn(f"{path} is not a readable sweep record; run {run.name!r} "
                              "is run again", stacklevel=3)
            elif not _same_run(record, run, same_config):
                raise ValueError(
                    f"{path} holds run {run.name!r} with fn={record['fn']!r}, "
                    f"seed={record['seed']!r}, config={record['config']!r}, but this sweep "
                    f"has fn={run.fn!r}, seed={run.seed!r}, config={_normalised(run.config)!r}."
                    " Use another results folder, or a fresh start (no --resume) to discard "
                    "the old results")
            else:
                done[run.name] = record["result"]
                continue
        todo.append(run)
    if not resume:  # a fresh start: no old result of this sweep's runs survives it
        old = [p for run in todo for p in (_result_path(results_dir, run.name),
                                           _failure_path(results_dir, run.name)) if p.exists()]
        for path in old:
            path.unlink()
        if old:
            progress.say(f"fresh start: removed {len(old)} old file(s) of these runs from "
                         f"{results_dir} (--resume keeps them)")
    return done, todo


def _dask_executor(scheduler: str, jobs: int):
    """A Dask executor for `scheduler` and a function closing what was opened for it."""
    try:
        import distributed
    except ImportError as e:
        raise ImportError(f"--scheduler {scheduler} needs Dask distributed, which is not "
                          f"installed. {_INSTALL_HINT}") from e
    cluster = None
    if scheduler == "local":
        # Single-threaded worker processes, like --jobs: one run per core, and a run that
        # kills its process takes only its own worker (which Dask restarts). A Dask
        # scheduler runs code for any client that connects, so this one listens on
        # 127.0.0.1 only, with TLS both ways (``Security.temporary``): a certificate made
        # for this sweep, held in memory, that other users of the machine do not have.
        cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1,
                                           processes=True, dashboard_address=None,
                                           host="127.0.0.1", protocol="tls://",
                                           security=_temporary_security())
        client = distributed.Client(cluster)
    else:
        if not scheduler.startswith("tls://"):
            print(f"warning: --scheduler {scheduler}: a Dask scheduler runs code for every client "
                  "that reaches it; keep it on a network only you use, or secure it with TLS "
                  "(https://distributed.dask.org/en/latest/tls.html)", file=sys.stderr)
        client = distributed.Client(scheduler)
    # pure=False: a rerun is a new computation, never a result Dask cached from before.
    executor = client.get_executor(pure=False)

    def close():
        client.close()
        if cluster is not None:
            cluster.close()

    return executor, close


def _temporary_security():
    """TLS credentials made for one local cluster (its scheduler, workers and client)."""
    from distributed.security import Security

    try:
        return Security.temporary()
    except ImportError as e:  # it makes the certificate with the cryptography package
        raise ImportError("--scheduler local secures its cluster with TLS credentials made "
                          "for the sweep, which needs the cryptography package: pip install "
                          f"cryptography. {_INSTALL_HINT}") from e


def _error_text(future: cf.Future) -> str:
    if future.cancelled():
        return "cancelled"
    exc = future.exception()
    if isinstance(exc, _RunFailed):
        return str(exc)
    # Includes the remote traceback where the executor kept it (ProcessPoolExecutor's
    # _RemoteTraceback, Dask's tblib).
    return "".join(traceback.format_exception(exc))


def run_sweep(runs: list[Run], results_dir: str | Path, *, jobs: int = 1,
              scheduler: str | None = None, executor: cf.Executor | None = None,
              resume: bool = False, threads_per_run: int | None = 1,
              progress: bool = True, same_config=None) -> SweepResult:
    """Run every (configuration, seed) of `runs`, saving each result as it finishes.

    Where: `jobs` local child processes (one per run, at most `jobs` at once) by default;
    `executor`, any concurrent.futures.Executor; or `scheduler`, a Dask scheduler address
    ("tcp://host:8786") or "local" for a LocalCluster of `jobs` workers (with a remote
    scheduler `jobs` is unused: the cluster's workers decide).
    `resume` loads the runs already saved in `results_dir` and runs the rest; without it
    the saved files of these runs are deleted first (fresh start).
    `threads_per_run` limits BLAS/OpenMP/torch threads in each run (None: leave them).
    `progress` prints the progress and failure lines to stderr.
    `same_config(saved, new)` says whether a saved run's configuration is this run's
    (default: equal as JSON).
    Raises ValueError for bad arguments or a saved run that contradicts this sweep; a
    failing run is not raised but reported in the returned :class:`SweepResult`.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive int, got {jobs!r}")
    if threads_per_run is not None and (not isinstance(threads_per_run, int)
                                        or threads_per_run < 1):
        raise ValueError(f"threads_per_run must be a positive int or None, "
                         f"got {threads_per_run!r}")
    if executor is not None and scheduler is not None:
        raise ValueError("give either executor= or scheduler=, not both")
    runs = list(runs)
    _check_runs(runs)
    results_dir = Path(results_dir)
    results_dir.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    report = _Progress(len(runs), progress, t0)
    done, todo = _plan(runs, results_dir, resume, report, same_config)
    failed: dict[str, str] = {}
    user_errors: dict[str, dict] = {}
    if not todo:
        if runs:
            report.say(f"all {len(runs)} runs already in {results_dir}, nothing to run")
        return SweepResult({r.name: done[r.name] for r in runs}, failed,
                           time.perf_counter() - t0)

    local = close = None
    if executor is not None:
        where = f"the given {type(executor).__name__}"
        submit = lambda run: executor.submit(_timed_call, run, threads_per_run)  # noqa: E731
    elif scheduler is not None:
        executor, close = _dask_executor(scheduler, jobs)
        where = f"Dask ({scheduler})"
        submit = lambda run: executor.submit(_timed_call, run, threads_per_run)  # noqa: E731
    else:
        local = _LocalProcesses(jobs, threads_per_run)
        where = f"{jobs} local process{'es' if jobs > 1 else ''}"
        submit = local.submit
    report.say(f"{len(runs)} runs: {len(done)} already saved, {len(todo)} to run on {where}")

    futures: dict[cf.Future, Run] = {}
    try:
        for run in todo:
            # Every executor gets the configuration as JSON gives it back (lists, not
            # tuples), so fn sees the same dict wherever it runs.
            futures[submit({**asdict(run), "config": _normalised(run.config)})] = run
        waiting = set(futures)
        while waiting:
            finished, waiting = cf.wait(waiting, timeout=1.0, return_when=cf.FIRST_COMPLETED)
            for future in finished:
                run = futures[future]
                if future.cancelled() or future.exception() is not None:
                    failed[run.name] = _error_text(future)
                    user_error = _user_error(future)
                    if user_error is not None:
                        user_errors[run.name] = user_error
                    _record_failure(results_dir, run, failed[run.name], report, user_error)
                else:
                    outcome = future.result()
                    _write_json_atomic(_result_path(results_dir, run.name), {
                        **asdict(run), "config": _normalised(run.config),
                        "result": outcome["result"], "seconds": outcome["seconds"]})
                    _failure_path(results_dir, run.name).unlink(missing_ok=True)
                    done[run.name] = outcome["result"]
            # Local futures say exactly when their child runs; other executors' may not.
            running = sum(f.running() if local else 1 for f in waiting)
            report.update(len(done), running, len(failed))
    except BaseException:  # Ctrl-C or an error of the sweep itself: stop the workers
        for future in futures:
            future.cancel()
        raise
    finally:
        if local is not None:
            local.close()
        if close is not None:
            close()

    seconds = time.perf_counter() - t0
    if failed:
        report.say(f"{len(failed)} of {len(runs)} runs FAILED: {', '.join(failed)} "
                   f"(details in {results_dir}/<name>.failed.txt)")
    report.say(f"done: {len(done)}/{len(runs)} finished in {seconds:.0f} s")
    order = [r.name for r in runs]
    return SweepResult({n: done[n] for n in order if n in done},
                       {n: failed[n] for n in order if n in failed}, seconds,
                       {n: user_errors[n] for n in order if n in user_errors})


def _user_error(future: cf.Future) -> dict | None:
    """A failed run's error as ``user_errors.describe`` gives it, if a user caused it."""
    if future.cancelled():
        return None
    exc = future.exception()
    return exc.user_error if isinstance(exc, _RunFailed) else describe(exc)


def _record_failure(results_dir: Path, run: Run, error: str, report: _Progress,
                    user_error: dict | None = None) -> None:
    if user_error is not None:  # the user's to fix: the one line that says how (no config)
        report.say(f"FAILED {run.name} (seed {run.seed}): {one_line(rebuild(user_error))}")
    else:
        last_line = error.strip().splitlines()[-1] if error.strip() else "?"
        report.say(f"FAILED {run.name} (fn {run.fn}, config {json.dumps(run.config)}, "
                   f"seed {run.seed}): {last_line}")
    _failure_path(results_dir, run.name).write_text(
        f"run {run.name}\nfn {run.fn}\nconfig {json.dumps(run.config)}\nseed {run.seed}\n\n"
        f"{error}\n")


# ---------------------------------------------------------------------------------------
# The command line, shared by the experiment scripts.


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --jobs, --scheduler and --resume to an experiment script's parser."""
    group = parser.add_argument_group("sweep (where the runs go)")
    group.add_argument("--jobs", type=_positive_int, default=1, metavar="N",
                       help="local worker processes, one run each at a time (default 1)")
    group.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on a Dask cluster instead: its scheduler's address "
                            "(tcp://host:8786), or 'local' for a LocalCluster of --jobs "
                            "workers; needs the extra: pip install 'dyna_robot[sweep]'")
    group.add_argument("--resume", action="store_true",
                       help="keep the runs already saved and run only the missing or failed "
                            "ones (without it, the saved runs of this sweep are discarded)")


def sweep_options(args: argparse.Namespace) -> dict:
    """The run_sweep keyword arguments from arguments parsed with add_sweep_arguments."""
    return {"jobs": args.jobs, "scheduler": args.scheduler, "resume": args.resume}


# ---------------------------------------------------------------------------------------
# A small CPU-bound run, for the tests and experiments/bench/bench_sweep.py.


def demo_run(config: dict, seed: int) -> dict:
    """``config["n"]`` steps of a seeded random tanh recurrence on ``config["size"]``
    numbers (default 32): a fixed amount of single-core CPU work, ~3 µs a step, whose
    numbers depend on the seed only. ``config["sleep"]`` adds idle seconds."""
    import numpy as np

    n, size = int(config.get("n", 10_000)), int(config.get("size", 32))
    rng = np.random.default_rng(seed)
    weights = rng.standard_normal((size, size)) / np.sqrt(size)
    x = rng.standard_normal(size)
    total = 0.0
    for _ in range(n):
        x = np.tanh(weights @ x + 0.1)
        total += x[0]
    if config.get("sleep"):
        time.sleep(float(config["sleep"]))
    return {"mean_x0": total / max(n, 1), "final_sum": float(x.sum()), "n": n}
