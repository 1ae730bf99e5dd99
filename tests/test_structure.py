"""The package's structure as the restructuring issue fixed it: the loop's parts declare
their protocols, the agent packages do not import each other, the seed streams of
different seeds are independent, and ``import dyna_robot`` registers every env id."""

import ast
import inspect
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

import dyna_robot
from dyna_robot.loop_parts import Learner, World, WorldModel
from dyna_robot.robot.driver import STREAMS
from dyna_robot.seeding import integer_seeds, spawn_streams

PACKAGE = Path(dyna_robot.__file__).parent
AGENTS = ("mbpo", "mpc", "dreamer")


def _imports(path: Path) -> set[str]:
    """The dyna_robot modules a file imports, as absolute names."""
    tree = ast.parse(path.read_text())
    here = ["dyna_robot"] + list(path.relative_to(PACKAGE).with_suffix("").parts[:-1])
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = here[:len(here) - node.level + 1] if node.level else []
            name = ".".join(base + ([node.module] if node.module else []))
            found.add(name)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {n for n in found if n.startswith("dyna_robot")}


@pytest.mark.parametrize("agent", AGENTS)
def test_no_agent_package_imports_another(agent):
    others = [f"dyna_robot.{o}" for o in AGENTS if o != agent]
    for path in (PACKAGE / agent).glob("*.py"):
        bad = [m for m in _imports(path) if any(m == o or m.startswith(o + ".") for o in others)]
        assert not bad, f"{path.name} imports {bad}"


def test_the_robot_layer_and_the_report_core_import_no_agent_package():
    for folder in ("robot", "report", "worlds"):
        for path in (PACKAGE / folder).glob("*.py"):
            bad = [m for m in _imports(path) if m.split(".")[1:2] and m.split(".")[1] in AGENTS]
            assert not bad, f"{folder}/{path.name} imports {bad}"


# the agents' substrate, the report's core and the analysis over runs: what infra/ (the top:
# CLI, registry, sweep, experiment, plotting of experiments) is built on, so none of it may
# import infra/
CORE_FOLDERS = ("worlds", "report", "robot", "mbpo", "mpc", "dreamer", "analysis")
CORE_FILES = ("dyna.py", "loop_parts.py", "lane_schedule.py")


def test_nothing_below_the_top_layer_imports_infra():
    files = [PACKAGE / name for name in CORE_FILES]
    for folder in CORE_FOLDERS:
        files += sorted((PACKAGE / folder).glob("*.py"))
    assert len(files) > 60
    bad = {str(path.relative_to(PACKAGE)): sorted(m for m in _imports(path)
                                                  if m == "dyna_robot.infra" or m.startswith("dyna_robot.infra."))
           for path in files}
    bad = {name: found for name, found in bad.items() if found}
    assert not bad, f"the core imports the top layer: {bad}"


def test_the_agents_substrate_imports_no_analysis_over_runs():
    """Analysis over runs (scoring over seeds, collapse, failures, curves) reads what the
    agents produce, so the agents and their substrate are built without it."""
    for folder in ("worlds", "robot", "mbpo", "mpc", "dreamer"):
        for path in (PACKAGE / folder).glob("*.py"):
            bad = [m for m in _imports(path) if m == "dyna_robot.analysis" or m.startswith("dyna_robot.analysis.")]
            assert not bad, f"{folder}/{path.name} imports {bad}"


def test_every_part_declares_its_protocol():
    from dyna_robot.dreamer.dyna_parts import DreamerLearner, DreamerModel
    from dyna_robot.mbpo.sac_learner import SACLearner
    from dyna_robot.mpc.agent import MPCLearner
    from dyna_robot.mpc.table_mpc import TableMPC
    from dyna_robot.report.neural_model import NeuralWorldModel
    from dyna_robot.report.neural_q import NeuralQ
    from dyna_robot.report.table_model import PerfectModel, TableModel
    from dyna_robot.report.tabular import TabularQ
    from dyna_robot.robot.world import RobotWorld
    from dyna_robot.robot.world_models import EnsembleModel, NoModel, SimulatorModel
    from dyna_robot.worlds import GridWorld
    from dyna_robot.worlds.robot_grid import RobotGridWorld

    from dyna_robot.mbpo.sb3_reference import _Policy
    from dyna_robot.mpc.planners import CEM, Planner, RandomShooting
    from dyna_robot.robot.parts import EvaluatedPolicy, RobotLearner, RobotModel
    from dyna_robot.robot.scoring import _Predicting
    from dyna_robot.worlds.grid import GridWorldPerLane

    declared = {World: (GridWorld, GridWorldPerLane, RobotGridWorld, RobotWorld),
                WorldModel: (TableModel, PerfectModel, NeuralWorldModel),
                RobotModel: (EnsembleModel, SimulatorModel, NoModel, DreamerModel),
                Learner: (TabularQ, NeuralQ, TableMPC),
                RobotLearner: (SACLearner, MPCLearner, DreamerLearner),
                EvaluatedPolicy: (_Predicting, _Policy),
                Planner: (CEM, RandomShooting)}
    for protocol, parts in declared.items():
        for cls in parts:
            assert protocol in cls.__mro__, cls  # it subclasses the protocol, so it declares it
            # and it has every required method: it can be built
            assert not inspect.isabstract(cls), (cls, cls.__abstractmethods__)


REQUIRED = {  # each protocol's required methods, as the report's loop and the robot layer call them
    "loop_parts.World": {"reset", "step"},
    "loop_parts.WorldModel": {"observe", "sample_starts", "predict"},
    "loop_parts.Learner": {"act", "update"},
    "robot.parts.EvaluatedPolicy": {"mean_action", "new_trial"},
    "robot.parts.RobotLearner": {"act", "update", "mean_action", "new_trial", "state_dict",
                                 "load_state_dict"},
    "robot.parts.RobotModel": {"observe", "sample_starts", "predict", "state_dict", "load_state_dict"},
    "mpc.planners.Planner": {"reset", "plan"},
}


@pytest.mark.parametrize("name", sorted(REQUIRED))
def test_a_part_missing_a_required_method_cannot_be_built(name):
    import importlib

    module, _, cls_name = name.rpartition(".")
    protocol = getattr(importlib.import_module(f"dyna_robot.{module}"), cls_name)
    assert protocol.__abstractmethods__ == REQUIRED[name]
    stub = lambda self, *args, **kwargs: None  # noqa: E731
    for missing in REQUIRED[name]:
        lacking = type("Lacking", (protocol,), {m: stub for m in REQUIRED[name] - {missing}})
        with pytest.raises(TypeError, match=missing):
            lacking()
    type("Complete", (protocol,), {m: stub for m in REQUIRED[name]})()  # all of them: it builds


# a capability probe: hasattr, or getattr of a name written in the source (a part's
# optional method or attribute); getattr of a variable name (a dataclass's fields) and
# of a dunder (a function's name, for the record) read what is there by construction
PROBE = re.compile(r"""hasattr\(|getattr\([^,()]+,\s*["'](?!__)""")


def test_no_capability_is_found_by_probing_in_the_loop_the_robot_layer_or_the_agents():
    files = [PACKAGE / "dyna.py", PACKAGE / "lane_schedule.py", PACKAGE / "loop_parts.py"]
    for folder in ("robot", "mbpo", "mpc", "dreamer"):
        files += sorted((PACKAGE / folder).glob("*.py"))
    assert len(files) > 30
    for path in files:
        source = path.read_text()
        found = PROBE.findall(source)
        assert not found, f"{path.relative_to(PACKAGE)} probes a capability: {found}"
        assert "stateful" not in source
    # the pattern catches both words
    assert PROBE.search('hasattr(learner, "sac")') and PROBE.search("getattr(learner, 'sac', None)")
    assert not PROBE.search("getattr(self, name)") and not PROBE.search('getattr(fn, "__module__")')


def _generator_states(build, config, seed: int) -> list[bytes]:
    """Every generator a run of ``build`` starts with, as bytes of its initial state."""
    agent = build(config, spawn_streams(seed, STREAMS))
    states = []
    for part in (agent.world, agent.model, agent.learner):
        for value in vars(part).values():
            if isinstance(value, torch.Generator):
                states.append(bytes(value.get_state().numpy()))
            elif isinstance(value, np.random.Generator):
                states.append(repr(value.bit_generator.state).encode())
    states.append(repr(agent.world.env.np_random.bit_generator.state).encode())
    return states


@pytest.mark.parametrize("agent", AGENTS)
def test_the_streams_of_seed_s_and_s_plus_1_share_no_generator_state(agent):
    import importlib
    run = importlib.import_module(f"dyna_robot.{agent}.run")
    tiny = {"mbpo": dict(ensemble_size=2, n_elites=1, model_hidden=8, sac_hidden=8, rollout_batch=4),
            "mpc": dict(ensemble_size=2, n_elites=1, model_hidden=8, candidates=4, value_bootstrap=True),
            "dreamer": dict(deter=8, stoch=2, classes=2, hidden=8, reward_bins=11)}[agent]
    config = run.CONFIG(**tiny)
    a, b = _generator_states(run.build, config, 4), _generator_states(run.build, config, 5)
    assert len(a) >= 3
    assert len(set(a)) == len(a)  # one run's streams differ from each other
    assert not set(a) & set(b)  # and from every stream of the next seed's run
    assert _generator_states(run.build, config, 4) == a  # the same seed, the same streams


def test_seed_streams_are_spawned_not_offset():
    s0, s1 = spawn_streams(0, STREAMS), spawn_streams(1, STREAMS)
    drawn0 = {name: tuple(ss.generate_state(4)) for name, ss in s0.items()}
    drawn1 = {name: tuple(ss.generate_state(4)) for name, ss in s1.items()}
    assert not set(drawn0.values()) & set(drawn1.values())
    assert integer_seeds(s0["evaluation"], 5) == integer_seeds(spawn_streams(0, STREAMS)["evaluation"], 5)
    with pytest.raises(ValueError, match="distinct"):
        spawn_streams(0, ("a", "a"))


def _runs_in_a_fresh_interpreter(script: str) -> None:
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_import_dyna_robot_registers_every_env_without_torch_or_pymunk():
    _runs_in_a_fresh_interpreter(
        "import sys, dyna_robot, gymnasium as gym\n"
        "assert 'torch' not in sys.modules and 'pymunk' not in sys.modules\n"
        "for env_id in ('DynaRobot/Robot-v0', 'DynaRobot/RobotMaze-Shaped-v0', 'DynaRobot/GridMaze-v0'):\n"
        "    gym.make(env_id).reset(seed=0)\n")


def test_the_shaped_id_is_the_robot_experiments_world():
    import gymnasium as gym

    from dyna_robot.mbpo import MBPOConfig
    from dyna_robot.worlds.registration import SHAPED

    settings = MBPOConfig().env_settings()
    assert {k: settings[k] for k in SHAPED} == SHAPED
    by_name = gym.make("DynaRobot/RobotMaze-Shaped-v0").unwrapped
    ours = MBPOConfig().make_env()
    for attr in ("shaping", "action_noise"):
        assert getattr(by_name.world, attr) == getattr(ours.world, attr)
    a, _ = by_name.reset(seed=3)
    b, _ = ours.reset(seed=3)
    for _ in range(20):
        np.testing.assert_array_equal(a, b)
        a, ra, *_ = by_name.step(np.array([0.7, -0.2]))
        b, rb, *_ = ours.step(np.array([0.7, -0.2]))
        assert ra == rb


def test_a_fresh_process_makes_the_task_by_module_prefixed_id():
    """A worker process that never imported the package (a vectorised env's spawned worker)
    makes the experiments' task by Gymnasium's "module:id" form."""
    _runs_in_a_fresh_interpreter(
        "import gymnasium as gym\n"
        "env = gym.make('dyna_robot:DynaRobot/RobotMaze-Shaped-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "assert obs.shape == (4,) and env.spec.max_episode_steps == 200\n")
