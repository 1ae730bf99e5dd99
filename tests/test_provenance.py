"""Every experiment JSON and every robot run's config.json name the versions and the CPU
they were computed with, so that a rerun elsewhere can tell round-off from a change."""

import json

import numpy as np

import dyna_robot
from dyna_robot.infra.experiment import main
from dyna_robot.infra.registry import load_experiment
from dyna_robot.mbpo import MBPOConfig, train
from dyna_robot.provenance import LIBRARIES, cpu_name, machine

KEYS = {"dyna_robot", "python", *LIBRARIES, "cpu", "architecture"}


def test_the_machine_names_every_library_and_the_cpu():
    record = machine()
    assert set(record) == KEYS
    assert record["numpy"] == np.__version__ and record["dyna_robot"] == dyna_robot.__version__
    assert record["cpu"] and isinstance(record["cpu"], str)
    record["numpy"] = "changed"
    assert machine()["numpy"] == np.__version__  # each caller gets its own copy


def test_the_cpu_is_read_from_cpuinfo_else_from_platform(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nvendor_id\t: Acme\nmodel name\t: Acme Turbo 9000 @ 3.0GHz\n")
    assert cpu_name(info) == "Acme Turbo 9000 @ 3.0GHz"
    assert cpu_name(tmp_path / "none")  # no /proc (macOS, Windows): platform's answer


def test_an_experiments_json_names_the_machine(tmp_path):
    main(load_experiment("fig_2_world"), ["--out", str(tmp_path)])
    record = json.loads((tmp_path / "fig_2_world.json").read_text())
    assert record["machine"] == machine()


def test_a_run_folder_names_the_machines_it_was_computed_on(tmp_path):
    config = MBPOConfig(env_id="Pendulum-v1", termination="none", use_model=False,
                        total_steps=10, init_steps=10, eval_every=10, eval_episodes=1,
                        checkpoint_every=10, sac_hidden=8, env_kwargs={"max_episode_steps": 5})
    train(config, seed=0, out_dir=tmp_path, progress=False)
    path = tmp_path / "config.json"
    assert json.loads(path.read_text())["machines"] == [machine()]
    # a run started elsewhere and resumed here lists both, oldest first
    record = json.loads(path.read_text())
    elsewhere = {**machine(), "cpu": "another CPU"}
    path.write_text(json.dumps({**record, "machines": [elsewhere]}))
    train(config, seed=0, out_dir=tmp_path, progress=False, resume=True)
    assert json.loads(path.read_text())["machines"] == [elsewhere, machine()]
    train(config, seed=0, out_dir=tmp_path, progress=False, resume=True)  # here again
    assert json.loads(path.read_text())["machines"] == [elsewhere, machine()]
    train(config, seed=0, out_dir=tmp_path, progress=False)  # afresh: this machine only
    assert json.loads(path.read_text())["machines"] == [machine()]
