"""What a user of ``MBPOConfig`` is told: every setting with its default and its words in
``help()``, and a warning where a Gymnasium task is left on the maze's SAC settings."""

import pydoc
import warnings
from dataclasses import fields

import pytest

from dyna_robot.errors import MazeDefaultsWarning
from dyna_robot.mbpo import MBPOConfig
from dyna_robot.robot.config import field_docs


def test_help_lists_every_setting_with_its_default_and_docstring():
    text = pydoc.render_doc(MBPOConfig, renderer=pydoc.plaintext)
    assert "model-free SAC" in text  # the class's own words
    assert "updates_per_step = 10" in text and "G, SAC gradient steps per real step" in text
    # the settings it inherits are listed too, with theirs
    assert "max_episode_steps = None" in text and "the task's own limit" in text
    assert "model_hidden = 200" in text and "env_kwargs = {}" in text
    docs = field_docs(MBPOConfig)
    assert set(docs) == {f.name for f in fields(MBPOConfig)}  # every setting has words


def test_a_gymnasium_task_left_on_the_mazes_sac_settings_is_warned_of():
    with pytest.warns(MazeDefaultsWarning, match="updates_per_step=10.*init_alpha=0.1"):
        MBPOConfig(env_id="Pendulum-v1", termination="none")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails these
        MBPOConfig()  # the maze: its own settings
        MBPOConfig(env_id="Pendulum-v1", termination="none", updates_per_step=1)  # chosen
