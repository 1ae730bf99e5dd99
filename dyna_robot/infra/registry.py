"""Finds the experiment scripts in ``experiments/`` so the CLI can list and run them.

A script in ``experiments/`` (not its subfolders: the benchmarks live in
``experiments/bench/``) is an experiment when its file name does not start with ``_`` and
it defines ``EXPERIMENT``. The folder is found from the package's own location (the
repository root), never from the working directory.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from .experiment import REPO_ROOT, Experiment

EXPERIMENTS_DIR = REPO_ROOT / "experiments"

# The order `dyna-robot reproduce` runs them in: the report's own figure order.
ORDER = ("fig_1_dyna_architecture", "fig_2_world", "fig_3_lookup_table", "sec_1_policy", "sec_1_gain", "sutton_barto_fig_8_2",
         "fig_4_1_representations", "fig_4_2_hidden_units", "fig_4_5_step_size",
         "fig_4_8_momentum", "sec_4_2_hidden_layers", "sec_4_2_sample_size",
         "sec_4_2_noisy_samples",
         "sec_4_3_neural_dyna", "fig_4_10_path_length_vs_p", "fig_4_11_policy_maps",
         "sec_4_3_model_errors", "sec_5_neural_q", "sec_5_neural_q_settings", "table_vs_network",
         # the future-work group: what report §6 names and never built (outside `reproduce`)
         "sec_6_boltzmann_world_model", "mpc_grid",
         "robot_world", "robot_tabular_dyna", "mbpo_benchmarks", "mbpo_robot", "mbpo_robot_sparse", "robot_collapse", "mbpo_rollout_length",
         "model_error_compounding", "mpc_robot", "mpc_horizon", "mpc_value_error", "dreamer_robot",
         "dreamer_imagination", "dreamer_pendulum",
         # the sensitivity group: what the report leaves open, and the package's contrast
         "network_choices", "contrast_network")


def _module(path: Path):
    spec = importlib.util.spec_from_file_location(f"dyna_robot_experiments.{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses in a script look their module up there
    spec.loader.exec_module(module)
    return module


def _load(path: Path) -> Experiment:
    module = _module(path)
    experiment = getattr(module, "EXPERIMENT", None)
    if not isinstance(experiment, Experiment):
        raise TypeError(f"{path} defines no EXPERIMENT = Experiment(...)")
    return experiment


def experiment_paths() -> dict[str, Path]:
    if not EXPERIMENTS_DIR.is_dir():
        raise FileNotFoundError(
            f"no experiments/ folder at {EXPERIMENTS_DIR}: the experiment scripts live in the "
            "repository; clone it and install it with `pip install -e .`")
    paths = {p.stem: p for p in EXPERIMENTS_DIR.glob("*.py") if not p.name.startswith("_")}
    rank = {name: i for i, name in enumerate(ORDER)}
    return dict(sorted(paths.items(), key=lambda kv: (rank.get(kv[0], len(rank)), kv[0])))


def load_experiment(name: str) -> Experiment:
    paths = experiment_paths()
    if name not in paths:
        raise KeyError(f"no experiment named {name!r}; `dyna-robot list` shows them: "
                       + ", ".join(paths))
    return _load(paths[name])


def experiment(name: str) -> Experiment:
    """The experiment named ``name`` (its ``run`` and ``plot``), for a script that composes
    experiments (``contrast_network`` runs five report scripts on their own questions), as
    ``dyna-robot reproduce`` does."""
    return load_experiment(name)


def contrast_agents(name: str) -> tuple:
    """The agents the experiment ``name`` declares (``CONTRAST_AGENTS``) for the package's
    contrast network, which its own ``run(args, agents=...)`` runs in ``contrast_network``
    (outside `dyna-robot reproduce`); refused where it declares none."""
    paths = experiment_paths()
    if name not in paths:
        raise KeyError(f"no experiment named {name!r}")
    agents = getattr(_module(paths[name]), "CONTRAST_AGENTS", None)
    if agents is None:
        raise TypeError(f"{paths[name]} declares no CONTRAST_AGENTS for the contrast network")
    return tuple(agents)


def experiment_module(name: str):
    """An experiment script as a module, for a variant that reuses its parts (the
    scripts are files, not a package: this is how one imports another)."""
    paths = experiment_paths()
    if name not in paths:
        raise KeyError(f"no experiment named {name!r}")
    return _module(paths[name])


def all_experiments() -> list[Experiment]:
    return [_load(p) for p in experiment_paths().values()]
