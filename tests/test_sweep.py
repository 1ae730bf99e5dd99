"""The sweep runner: results saved as they finish, resume, failures, executors, Dask."""

import argparse
import concurrent.futures as cf
import importlib.util
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from dyna_robot.infra import sweep
from dyna_robot.infra.sweep import Run, fn_name, load_results, run_sweep

DEMO = "dyna_robot.infra.sweep:demo_run"
DASK_REASON = "the optional Dask extra is not installed (pip install 'dyna_robot[sweep]')"


# Run functions, imported by name in the worker processes (this module is on the sys.path
# that the sweep hands its children).

def failing_run(config, seed):
    how = config["how"]
    if how == "raise":
        raise ValueError(f"boom at seed {seed}")
    if how == "exit":
        os._exit(3)
    if how == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    return {"seed": seed}


def counting_run(config, seed):
    """Logs each call; fails while `config["fail_unless"]` is missing, waits while
    `config["wait_for"]` is missing."""
    with open(config["log"], "a") as log:
        log.write(f"{config['tag']} {os.getpid()}\n")
    if config.get("fail_unless") and not os.path.exists(config["fail_unless"]):
        raise RuntimeError("not fixed yet")
    deadline = time.monotonic() + 30
    while config.get("wait_for") and not os.path.exists(config["wait_for"]):
        if time.monotonic() > deadline:
            raise TimeoutError("nobody released this run")
        time.sleep(0.05)
    return {"tag": config["tag"], "seed": seed}


def thread_report(config, seed):
    report = {var: os.environ.get(var) for var in sweep.THREAD_VARIABLES}
    if config.get("torch"):
        import torch  # imported after the worker set the variables, as a run would
        report["torch"] = torch.get_num_threads()
    return report


def demo_runs(seeds=(0, 1, 2), n=3000):
    return [Run(f"demo-seed{s}", DEMO, {"n": n}, s) for s in seeds]


def calls(log: Path) -> list[str]:
    return [line.split()[0] for line in log.read_text().splitlines()] if log.exists() else []


def alive(pid: int) -> bool:
    try:  # a zombie nobody reaps (container init) has exited all the same
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] not in "ZX"
    except FileNotFoundError:
        return False
    except OSError:
        try:
            os.kill(pid, 0)
            return True
        except ProcessLookupError:
            return False


# ---------------------------------------------------------------------------------------


def test_demo_run_is_deterministic_and_depends_on_the_seed():
    a, b = sweep.demo_run({"n": 500}, 0), sweep.demo_run({"n": 500}, 0)
    assert a == b and a != sweep.demo_run({"n": 500}, 1)
    assert json.loads(json.dumps(a)) == a


def test_each_run_is_saved_as_it_finishes_and_load_results_reads_them(tmp_path):
    (tmp_path / "other.json").write_text('{"not": "a sweep record"}')
    result = run_sweep(demo_runs(), tmp_path, jobs=2, progress=False)
    assert result.ok and result.exit_code == 0 and not result.failed
    assert list(result.results) == ["demo-seed0", "demo-seed1", "demo-seed2"]
    for run in demo_runs():
        record = json.loads((tmp_path / f"{run.name}.json").read_text())
        assert set(record) == {"name", "fn", "config", "seed", "result", "seconds"}
        assert (record["name"], record["fn"], record["config"], record["seed"]) == (
            run.name, DEMO, run.config, run.seed)
        assert record["result"] == result.results[run.name] and record["seconds"] > 0
    assert load_results(tmp_path) == result.results  # the foreign JSON file is skipped
    assert not list(tmp_path.glob("*.tmp"))


def test_identical_numbers_across_executors_for_the_same_seeds(tmp_path):
    runs = demo_runs()
    expected = {r.name: json.loads(json.dumps(sweep.demo_run(r.config, r.seed))) for r in runs}
    one = run_sweep(runs, tmp_path / "jobs1", jobs=1, progress=False)
    two = run_sweep(runs, tmp_path / "jobs2", jobs=2, progress=False)
    boom = Run("boom", fn_name(failing_run), {"how": "raise"}, 7)
    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        pooled = run_sweep(runs + [boom], tmp_path / "pool", executor=pool, progress=False)
    assert one.results == two.results == pooled.results == expected
    # An exception under a caller's executor fails that run only, with its traceback.
    assert list(pooled.failed) == ["boom"] and "boom at seed 7" in pooled.failed["boom"]
    assert pooled.exit_code == 1


def test_failing_workers_are_reported_and_the_others_finish(tmp_path, capsys):
    runs = [Run("ok-first", DEMO, {"n": 100}, 0),
            Run("raises", fn_name(failing_run), {"how": "raise"}, 1),
            Run("exits", fn_name(failing_run), {"how": "exit"}, 2),
            Run("killed", fn_name(failing_run), {"how": "kill"}, 3),
            Run("no-module", "no_such_module_xyz:f", {}, 4),
            Run("no-function", "dyna_robot.infra.sweep:no_such_function", {}, 5),
            Run("no-colon", "dyna_robot.infra.sweep", {}, 6),
            Run("ok-last", DEMO, {"n": 100}, 1)]
    result = run_sweep(runs, tmp_path, jobs=2)
    assert list(result.results) == ["ok-first", "ok-last"]
    assert set(result.failed) == {"raises", "exits", "killed", "no-module", "no-function",
                                  "no-colon"}
    assert not result.ok and result.exit_code == 1
    failed = result.failed
    assert "ValueError: boom at seed 1" in failed["raises"]
    assert failed["exits"] == "worker process died (exit code 3)"
    assert failed["killed"] == "worker process died (exit code -9, SIGKILL)"
    assert "cannot import module 'no_such_module_xyz'" in failed["no-module"]
    assert "has no 'no_such_function'" in failed["no-function"]
    assert "fn must be 'module:function'" in failed["no-colon"]
    # Each failure is on stderr with its configuration and seed, and kept in a file.
    err = capsys.readouterr().err
    assert (f'[sweep] FAILED killed (fn {fn_name(failing_run)}, config {{"how": "kill"}}, '
            'seed 3): worker process died (exit code -9, SIGKILL)') in err
    assert "[sweep] 2/8 finished, 0 running, 6 failed" in err
    assert "seed 3" in (tmp_path / "killed.failed.txt").read_text()
    assert set(load_results(tmp_path)) == {"ok-first", "ok-last"}


@pytest.mark.slow  # two sweeps over worker processes: 2-4 s
def test_an_interrupted_sweep_resumes_with_only_the_missing_runs(tmp_path):
    """SIGKILL the sweep process mid-way: what finished stays, its orphaned workers quit,
    and --resume reruns only the runs that had not finished."""
    out, log, release = tmp_path / "results", tmp_path / "calls.log", tmp_path / "release"

    def runs():
        return [Run(tag, fn_name(counting_run),
                    {"log": str(log), "tag": tag, **({"wait_for": str(release)}
                                                    if tag in "cd" else {})}, i)
                for i, tag in enumerate("abcd")]

    script = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})
        from dyna_robot.infra.sweep import Run, run_sweep
        runs = [Run(**r) for r in {[r.__dict__ for r in runs()]!r}]
        run_sweep(runs, {str(out)!r}, jobs=2, progress=False)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 30
        while not ((out / "a.json").exists() and (out / "b.json").exists()
                   and sorted(calls(log)) == ["a", "b", "c", "d"]):
            assert proc.poll() is None and time.monotonic() < deadline, "sweep did not start"
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait()
    saved = {n: (out / f"{n}.json").read_bytes() for n in "ab"}
    assert not (out / "c.json").exists() and not (out / "d.json").exists()
    # The children of c and d see their sweep die and leave (no orphan burning a core).
    pids = [int(line.split()[1]) for line in log.read_text().splitlines()
            if line.split()[0] in "cd"]
    deadline = time.monotonic() + 10
    while any(alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(pid) for pid in pids)

    release.touch()
    result = run_sweep(runs(), out, jobs=2, resume=True, progress=False)
    assert result.ok and list(result.results) == ["a", "b", "c", "d"]
    assert {n: r["tag"] for n, r in result.results.items()} == {t: t for t in "abcd"}
    assert sorted(calls(log)) == ["a", "b", "c", "c", "d", "d"]  # a and b not rerun
    assert all((out / f"{n}.json").read_bytes() == saved[n] for n in "ab")  # nor rewritten


def test_resume_reruns_failed_runs_and_a_fresh_start_reruns_all(tmp_path):
    out, log, fixed = tmp_path / "results", tmp_path / "calls.log", tmp_path / "fixed"
    runs = [Run("good", fn_name(counting_run), {"log": str(log), "tag": "good"}, 0),
            Run("flaky", fn_name(counting_run),
                {"log": str(log), "tag": "flaky", "fail_unless": str(fixed)}, 0)]
    first = run_sweep(runs, out, jobs=2, progress=False)
    assert list(first.failed) == ["flaky"] and (out / "flaky.failed.txt").exists()
    fixed.touch()
    second = run_sweep(runs, out, jobs=2, resume=True, progress=False)
    assert second.ok and set(second.results) == {"good", "flaky"}
    assert sorted(calls(log)) == ["flaky", "flaky", "good"]
    assert not (out / "flaky.failed.txt").exists()
    assert run_sweep(runs, out, resume=True, progress=False).results == second.results
    assert sorted(calls(log)) == ["flaky", "flaky", "good"]  # all saved: nothing ran

    # Without --resume the sweep's own old files go first; other runs' files stay.
    (out / "unrelated.json").write_text("{}")
    run_sweep(runs, out, jobs=2, progress=False)
    assert sorted(calls(log)) == ["flaky", "flaky", "flaky", "good", "good"]
    assert (out / "unrelated.json").exists()


def test_resume_refuses_a_saved_run_with_another_configuration(tmp_path):
    run_sweep(demo_runs(seeds=[0], n=200), tmp_path, progress=False)
    with pytest.raises(ValueError, match=r"holds run 'demo-seed0' with .*'n': 200.*"
                                         r"but this sweep has .*'n': 300"):
        run_sweep(demo_runs(seeds=[0], n=300), tmp_path, resume=True, progress=False)
    changed_seed = [Run("demo-seed0", DEMO, {"n": 200}, 1)]
    with pytest.raises(ValueError, match="demo-seed0"):
        run_sweep(changed_seed, tmp_path, resume=True, progress=False)
    assert json.loads((tmp_path / "demo-seed0.json").read_text())["config"] == {"n": 200}


def test_thread_settings_per_run(tmp_path, monkeypatch):
    has_torch = importlib.util.find_spec("torch") is not None  # not imported here
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    run = Run("threads", fn_name(thread_report), {"torch": has_torch}, 0)
    limited = run_sweep([run], tmp_path / "one", progress=False).results["threads"]
    assert all(limited[var] == "1" for var in sweep.THREAD_VARIABLES)
    if has_torch:
        assert limited["torch"] == 1
    untouched = Run("threads", fn_name(thread_report), {}, 0)
    left = run_sweep([untouched], tmp_path / "none", threads_per_run=None,
                     progress=False).results["threads"]
    assert left["OMP_NUM_THREADS"] == "3"


def test_bad_arguments_are_refused(tmp_path):
    runs = demo_runs(seeds=[0])
    for jobs in (0, -1):
        with pytest.raises(ValueError, match="jobs"):
            run_sweep(runs, tmp_path, jobs=jobs)
    with pytest.raises(ValueError, match="duplicate run name 'demo-seed0'"):
        run_sweep(runs + runs, tmp_path)
    with pytest.raises(ValueError, match="file-name safe"):
        run_sweep([Run("a/b", DEMO, {}, 0)], tmp_path)
    with pytest.raises(ValueError, match="not JSON-able"):
        run_sweep([Run("x", DEMO, {"f": object()}, 0)], tmp_path)
    with cf.ThreadPoolExecutor(1) as pool, pytest.raises(ValueError, match="not both"):
        run_sweep(runs, tmp_path, executor=pool, scheduler="local")
    assert not list(tmp_path.glob("*.json"))  # nothing ran


def test_command_line_options():
    parser = argparse.ArgumentParser()
    sweep.add_sweep_arguments(parser)
    assert sweep.sweep_options(parser.parse_args([])) == {
        "jobs": 1, "scheduler": None, "resume": False}
    args = parser.parse_args(["--jobs", "4", "--scheduler", "tcp://head:8786", "--resume"])
    assert sweep.sweep_options(args) == {"jobs": 4, "scheduler": "tcp://head:8786",
                                         "resume": True}
    with pytest.raises(SystemExit):
        parser.parse_args(["--jobs", "0"])


def test_fn_name():
    assert fn_name(sweep.demo_run) == DEMO
    with pytest.raises(ValueError, match="module-level"):
        fn_name(lambda config, seed: {})


def test_a_script_sweeps_its_own_function_and_exits_with_the_sweep_status(tmp_path):
    """`python experiments/x.py --jobs 2`: a function of __main__ is named by the script's
    path, the workers load that file (without running its __main__ block)."""
    script = tmp_path / "my_script.py"
    script.write_text(textwrap.dedent(f"""
        import argparse, json, sys
        from dyna_robot.infra.sweep import (Run, add_sweep_arguments, fn_name, run_sweep,
                                      sweep_options)

        def one_run(config, seed):
            if seed == 2:
                raise RuntimeError("seed 2 is broken")
            return {{"twice": 2 * seed, "scale": config["scale"]}}

        if __name__ == "__main__":
            parser = argparse.ArgumentParser()
            add_sweep_arguments(parser)
            args = parser.parse_args()
            runs = [Run(f"s{{seed}}", fn_name(one_run), {{"scale": 1.5}}, seed)
                    for seed in range(3)]
            result = run_sweep(runs, {str(tmp_path / "out")!r}, **sweep_options(args))
            print(json.dumps(result.results))
            raise SystemExit(result.exit_code)
    """))
    done = subprocess.run([sys.executable, str(script), "--jobs", "2"], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 1, done.stderr  # seed 2 failed
    assert json.loads(done.stdout) == {"s0": {"twice": 0, "scale": 1.5},
                                       "s1": {"twice": 2, "scale": 1.5}}
    assert "FAILED s2" in done.stderr and "seed 2 is broken" in done.stderr
    record = json.loads((tmp_path / "out" / "s1.json").read_text())
    assert record["fn"] == f"{script.resolve()}:one_run"


def test_a_scheduler_without_dask_says_how_to_install_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # makes `import distributed` fail
    with pytest.raises(ImportError, match=r"pip install \"dyna_robot\[sweep\]\""):
        run_sweep(demo_runs(seeds=[0]), tmp_path, scheduler="local", progress=False)


@pytest.mark.slow  # a Dask cluster beside local processes: 4-7 s
def test_a_local_dask_cluster_gives_the_same_numbers_as_local_processes(tmp_path):
    distributed = pytest.importorskip("distributed", reason=DASK_REASON)
    runs = demo_runs() + [Run("boom", fn_name(failing_run), {"how": "raise"}, 7)]
    local = run_sweep(runs, tmp_path / "local", jobs=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask = run_sweep(runs, tmp_path / "dask", scheduler=cluster.scheduler_address,
                         progress=False)
    assert dask.results == local.results and len(dask.results) == 3
    assert list(dask.failed) == ["boom"] and "boom at seed 7" in dask.failed["boom"]
    assert dask.exit_code == 1
    assert load_results(tmp_path / "dask") == load_results(tmp_path / "local")


@pytest.mark.slow  # starts a Dask cluster and kills a worker: 6-11 s
def test_scheduler_local_starts_its_own_cluster_and_survives_a_killed_worker(tmp_path):
    pytest.importorskip("distributed", reason=DASK_REASON)
    runs = demo_runs(seeds=[3, 4])
    killer = Run("killed", fn_name(failing_run), {"how": "kill"}, 0)
    result = run_sweep(runs + [killer], tmp_path, scheduler="local", jobs=2, progress=False)
    assert result.results == {r.name: sweep.demo_run(r.config, r.seed) for r in runs}
    # Dask retries the run on other workers (each restarted by its nanny), then gives up.
    assert list(result.failed) == ["killed"] and "KilledWorker" in result.failed["killed"]


def test_scheduler_local_listens_on_this_machine_only_and_only_to_its_own_client(tmp_path,
                                                                                  monkeypatch):
    """A Dask scheduler runs code for any client that connects: --scheduler local's is on
    127.0.0.1, with TLS both ways, so a client without the sweep's credentials -- another
    user of the machine -- is refused, with or without a certificate of its own."""
    distributed = pytest.importorskip("distributed", reason=DASK_REASON)
    pytest.importorskip("cryptography", reason="the local cluster's TLS needs cryptography")
    import asyncio
    import ssl

    from distributed.comm import connect
    from distributed.security import Security

    started = []

    class Recorded(distributed.LocalCluster):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            started.append(self.scheduler_address)

    monkeypatch.setattr(distributed, "LocalCluster", Recorded)
    executor, close = sweep._dask_executor("local", 1)
    try:
        address = started[0]
        assert address.startswith("tls://127.0.0.1:")
        ours = executor.submit(sweep.demo_run, {"n": 10}, 0).result()  # its own client works
        assert ours == sweep.demo_run({"n": 10}, 0)
        with pytest.raises(Exception, match="certificate does not match"):
            distributed.Client(address, timeout=30, security=Security.temporary())
        bare = ssl.create_default_context()
        bare.check_hostname, bare.verify_mode = False, ssl.CERT_NONE  # TLS, but no certificate

        async def intrude():
            comm = await connect(address, timeout=30, ssl_context=bare)
            await comm.write({"op": "identity"})
            return await comm.read()

        # refused: the server's alert (CERTIFICATE_REQUIRED) reaches the intruder, or, when
        # the server drops the handshake first (seen on a loaded machine), the intruder reads
        # an end of stream; either way it gets no answer (an accepted one reads its identity)
        refused = "CERTIFICATE_REQUIRED|EOF occurred in violation of protocol"
        with pytest.raises(Exception, match=refused):
            asyncio.run(intrude())
    finally:
        close()


def test_a_remote_scheduler_without_tls_gets_a_warning(monkeypatch, capsys):
    distributed = pytest.importorskip("distributed", reason=DASK_REASON)

    class Unconnected:  # no cluster needed: the warning comes before the connection
        def __init__(self, address):
            self.address = address

        def get_executor(self, pure):
            return None

    monkeypatch.setattr(distributed, "Client", Unconnected)
    sweep._dask_executor("tcp://head:8786", 1)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "runs code for every client" in err and "TLS" in err
