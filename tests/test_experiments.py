"""Every experiment script runs alone and through the CLI, and writes PNG + JSON."""

import json
import subprocess
import sys

import numpy as np
import pytest

from dyna_robot.infra import cli
from dyna_robot.infra.experiment import VERDICTS, main
from dyna_robot.infra.registry import EXPERIMENTS_DIR, all_experiments, load_experiment

NAMES = [e.name for e in all_experiments()]


def without_runtime(path):
    record = json.loads(path.read_text())
    record.pop("runtime")
    return record


def test_the_report_figures_are_registered():
    assert {"fig_1_dyna_architecture", "fig_2_world", "fig_3_lookup_table",
            "sutton_barto_fig_8_2"} <= set(NAMES)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_quick_run_writes_png_and_json_with_claim_and_verdict(name, tmp_path):
    main(load_experiment(name), ["--quick", "--out", str(tmp_path)])
    record = json.loads((tmp_path / f"{name}.json").read_text())
    assert (tmp_path / f"{name}.png").stat().st_size > 5000
    assert record["claim"] and record["verdict"] in VERDICTS and record["evidence"]
    assert record["quick"] is True and record["seed"] == 0
    assert {"config", "series", "runtime", "version"} <= set(record)
    for c in record["claims"]:
        assert c["verdict"] in VERDICTS
    # measured times differ between two runs of one seed: they belong in runtime only
    timed = [k for k in _keys(record["series"]) | _keys(record["config"])
             if k in ("cpu_s", "wall_s", "wall") or "per_update" in k or "ms_per" in k]
    assert not timed, f"machine-dependent times outside runtime: {timed}"
    if name in ("mbpo_robot", "mbpo_robot_sparse", "robot_collapse", "mbpo_rollout_length", "mpc_robot",
                "mpc_horizon", "dreamer_robot", "dreamer_pendulum"):
        assert (tmp_path / "runs" / name).is_dir()  # run folders go under --out
    if name == "mbpo_benchmarks":  # the model check of every MBPO run, from its checkpoint
        checks = record["ablations"]["Pendulum-v1"]["model_errors"]["per_seed"]
        assert checks and all(np.isfinite([c["one_step_state"], c["reward"]]).all() for c in checks)
        entropy = record["ablations"]["Pendulum-v1"]["entropy_target"]
        assert {"MBPO, SAC's entropy target", "MBPO", "SAC, G = 1"} <= set(entropy)
    if name == "mbpo_robot_sparse":  # the variant: its world, its own claims, no simulator run
        agents = record["config"]["agents"]
        assert record["config"]["shaping"] is False and all(a["shaping"] is False for a in agents.values())
        assert "MBPO, simulator as model" not in agents and len(record["claims"]) == 3
        assert all(c["claim"].startswith("With the reward only at G") for c in record["claims"])
    if name == "mbpo_robot":
        assert record["config"]["shaping"] == "smooth" and len(record["claims"]) == 4
    if name in ("mbpo_robot", "mbpo_robot_sparse"):  # the collapse after success, per agent
        for s in record["series"].values():
            assert s["collapse"]["runs"] == len(s["seeds"]) >= s["collapse"]["reached"]
            assert s["collapsed_at_end"]["without_checkpoint"] == 0  # its runs are under --out


def _keys(obj) -> set:
    """Every dict key in a JSON tree."""
    if isinstance(obj, dict):
        return set(obj) | set().union(*(_keys(v) for v in obj.values()))
    if isinstance(obj, list):
        return set().union(*(_keys(v) for v in obj)) if obj else set()
    return set()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sutton_barto_fig_8_2", "fig_3_lookup_table", "fig_4_8_momentum",
                                  "sec_5_neural_q", "mpc_grid", "table_vs_network"])
def test_same_seed_gives_the_same_json(name, tmp_path):
    experiment = load_experiment(name)
    for folder in ("a", "b"):
        main(experiment, ["--quick", "--seed", "11", "--out", str(tmp_path / folder)])
    assert without_runtime(tmp_path / "a" / f"{name}.json") == without_runtime(tmp_path / "b" / f"{name}.json")
    main(experiment, ["--quick", "--seed", "12", "--out", str(tmp_path / "c")])
    assert (without_runtime(tmp_path / "a" / f"{name}.json")["series"]
            != without_runtime(tmp_path / "c" / f"{name}.json")["series"])


def test_sutton_barto_json_holds_50_means_per_n(tmp_path):
    main(load_experiment("sutton_barto_fig_8_2"), ["--runs", "3", "--out", str(tmp_path)])
    steps = json.loads((tmp_path / "sutton_barto_fig_8_2.json").read_text())["series"]["steps_per_episode"]
    assert set(steps) == {"0", "5", "50"} and all(len(v) == 50 for v in steps.values())
    assert steps["50"][1] < steps["0"][1]  # planning pays off from the second episode


def test_redraw_uses_the_saved_json_without_rerunning(tmp_path, capsys):
    experiment = load_experiment("fig_2_world")
    main(experiment, ["--out", str(tmp_path)])
    png = tmp_path / "fig_2_world.png"
    png.unlink()
    main(experiment, ["--redraw", "--out", str(tmp_path)])
    assert png.exists()
    assert main(experiment, ["--redraw", "--out", str(tmp_path / "empty")]) == 2
    assert "--redraw needs" in capsys.readouterr().err


def test_script_runs_alone_from_any_working_directory(tmp_path):
    script = EXPERIMENTS_DIR / "fig_2_world.py"
    out = subprocess.run([sys.executable, str(script), "--out", str(tmp_path / "o")], cwd=tmp_path,
                         capture_output=True, text=True, check=True).stdout
    assert "fig_2_world: reproduced" in out
    assert (tmp_path / "o" / "fig_2_world.json").exists()


@pytest.mark.slow
def test_cli_list_figure_and_reproduce(tmp_path, capsys):
    assert cli.main(["list"]) == 0
    assert "fig_3_lookup_table" in capsys.readouterr().out
    assert cli.main(["figure", "fig_2_world", "--out", str(tmp_path / "one")]) == 0
    assert (tmp_path / "one" / "fig_2_world.png").exists()
    assert cli.main(["figure", "no_such_figure"]) == 2
    assert "no experiment named" in capsys.readouterr().err
    assert cli.main(["reproduce", "--quick", "--out", str(tmp_path / "all")]) == 0
    for experiment in all_experiments():  # `reproduce` runs the report's group; --all the rest
        assert (tmp_path / "all" / f"{experiment.name}.json").exists() == (experiment.group == "report")
    # through the sweep runner: --resume reruns nothing that finished
    written = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "all").glob("*.json")}
    assert cli.main(["reproduce", "--quick", "--out", str(tmp_path / "all"), "--resume"]) == 0
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "all").glob("*.json")} == written


def test_bad_experiment_arguments_are_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:  # refused by argparse, before any run starts
        main(load_experiment("sutton_barto_fig_8_2"), ["--runs", "0", "--out", str(tmp_path)])
    assert stop.value.code == 2
    assert "argument --runs: must be at least 1, got 0" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_readme_lists_every_figure_with_the_verdict_its_json_holds():
    from dyna_robot.infra.results_page import RESULTS_END, RESULTS_START

    readme = (EXPERIMENTS_DIR.parent / "README.md").read_text()
    assert RESULTS_START in readme and RESULTS_END in readme, "README.md has no results block"
    block = readme[readme.index(RESULTS_START):readme.index(RESULTS_END)]  # its table of experiments
    figures = EXPERIMENTS_DIR.parent / "figures"
    for name in NAMES:
        rows = [line for line in block.splitlines()
                if line.startswith("|") and f"experiments/{name}.py" in line]
        assert rows, f"README's figure table has no row for {name}"
        if load_experiment(name).full_run_pending:  # built, not yet run at full scale
            assert "not yet run at full scale" in rows[0], f"README claims a result for {name}"
            continue
        assert f"figures/{name}.png" in rows[0]
        record = json.loads((figures / f"{name}.json").read_text())
        assert record["quick"] is False, f"figures/{name}.json is not a full-scale run"
        cell = rows[0].split("|")[-2].lower()
        if "**" in cell:  # a bold verdict leads the cell; the rest may name claims' verdicts
            cell = cell.split("**")[1]
        said = next(v for v in ("not reproduced", "partly", "inconclusive", "untestable",
                                "future work, built", "reproduced", "") if v in cell)
        assert said == record["verdict"], f"README says {cell!r}, JSON {record['verdict']!r}"


def test_every_report_claim_carries_its_measure_with_interval_and_n():
    """A verdict is decided on an interval: every claim of every committed report record
    has its value, 95% interval (low <= value <= high) and n beside its verdict, and an
    inconclusive claim says how many runs would decide it."""
    for experiment in all_experiments():
        if experiment.group != "report":
            continue
        record = json.loads((EXPERIMENTS_DIR.parent / "figures" / f"{experiment.name}.json").read_text())
        for i, c in enumerate(record["claims"]):
            where = f"{experiment.name} claim {i + 1}"
            if c["verdict"] == "untestable" and "value" not in c:
                continue  # nothing the source lets us measure
            assert {"value", "interval", "n"} <= set(c), f"{where} has no measure"
            low, high = c["interval"]
            assert c["n"] >= 1 and low <= c["value"] <= high, (where, c["value"], c["interval"])
            if c["verdict"] == "inconclusive":
                assert "runs_to_decide" in c, where


def test_reproduce_passes_its_master_seed_to_every_experiment(tmp_path, monkeypatch):
    """`dyna-robot reproduce --seed 7`: each experiment's record is made with seed 7."""
    only = [e for e in all_experiments() if e.name == "fig_2_world"]
    monkeypatch.setattr(cli, "all_experiments", lambda: only)
    assert cli.main(["reproduce", "--seed", "7", "--out", str(tmp_path)]) == 0
    assert json.loads((tmp_path / "fig_2_world.json").read_text())["seed"] == 7
    # and it ends by writing the folder's results page, from the folder's records
    assert "### fig_2_world" in (tmp_path / "README.md").read_text()
    with pytest.raises(SystemExit):
        cli.main(["reproduce", "--seed", "-1"])


def test_verdict_stability_counts_flips_and_excuses_only_inconclusive_ones():
    import importlib.util

    path = EXPERIMENTS_DIR / "bench" / "verdict_stability.py"
    spec = importlib.util.spec_from_file_location("verdict_stability", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)

    def records(*verdicts):
        return {"x": {"verdict": "partly",
                      "claims": [{"claim": f"c{i}", "verdict": v} for i, v in enumerate(verdicts)]}}
    table = bench.stability_table({0: records("reproduced", "partly", "reproduced"),
                                   1: records("reproduced", "inconclusive", "not reproduced"),
                                   2: records("reproduced", "partly", "reproduced")})
    assert table["n_claims"] == 3 and table["n_stable"] == 1
    assert table["unexcused"] == ["x[2]"] and not table["met"]  # a flip between decisive words
    same = bench.stability_table({s: records("reproduced", "partly") for s in (0, 1, 2)})
    assert same["met"] and same["stable_share"] == 1.0


def test_verdict_stability_only_needs_a_kept_folder_and_report_experiments(tmp_path, capsys):
    import importlib.util

    path = EXPERIMENTS_DIR / "bench" / "verdict_stability.py"
    spec = importlib.util.spec_from_file_location("verdict_stability", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    with pytest.raises(SystemExit):
        bench.main(["--only", "fig_2_world"])  # no --keep: nothing to keep the others in
    assert "--keep" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        bench.main(["--only", "mbpo_robot", "--keep", str(tmp_path)])  # not a report experiment
    assert "mbpo_robot" in capsys.readouterr().err


def test_every_committed_verdict_is_one_of_the_vocabulary():
    """reproduced, partly, not reproduced, inconclusive, untestable, or future work, built:
    for every committed record and every claim in it."""
    for path in sorted((EXPERIMENTS_DIR.parent / "figures").glob("*.json")):
        record = json.loads(path.read_text())
        if "claims" not in record:  # a benchmark's numbers, not an experiment's record
            continue
        assert record["verdict"] in VERDICTS, (path.name, record["verdict"])
        for c in record["claims"]:
            assert c["verdict"] in VERDICTS, (path.name, c["verdict"])


def test_bench_robot_group_counts_runs_made_outside_a_sweep(tmp_path, monkeypatch):
    import importlib.util

    path = EXPERIMENTS_DIR / "bench" / "bench_robot_group.py"
    spec = importlib.util.spec_from_file_location("bench_robot_group", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    monkeypatch.setattr(bench, "FIGURES_DIR", tmp_path)
    for run, (wall, cpu) in {"a-seed0": (30.0, 20.0), "a-seed1": (50.0, 40.0)}.items():
        folder = tmp_path / "runs" / "made_alone" / run
        folder.mkdir(parents=True)
        # every row's times are cumulative: the last row is the run's
        (folder / "metrics.csv").write_text(f"step,wall_s,cpu_s\n0,1.0,1.0\n600,{wall},{cpu}\n")
    (tmp_path / "no_runs.json").write_text(json.dumps({"runtime": {"wall_s": 7.0, "cpu_s": 6.0}}))
    alone = bench.experiment_seconds("made_alone")
    assert (alone["runs"], alone["seconds"], alone["cpu_seconds"]) == (2, 80.0, 60.0)
    json_only = bench.experiment_seconds("no_runs")
    assert (json_only["runs"], json_only["seconds"], json_only["from"]) == (0, 7.0, "the JSON's runtime")
