"""The shared robot layer that MBPO, MPC and Dreamer all build on and none of them owns:
the pymunk robot as the loop's world (``world``), the ensemble world models (``ensemble``,
``batched``, ``world_models``), the buffers (``replay``), the settings every robot agent
shares (``config``), the driver of one run with evaluation, metrics, checkpoints and the
NaN guard (``driver``), the evaluation protocol's settings (``evaluation_protocol``), and
the sweep runner's entry for one run (``multi_seed``). Analysis over runs is
``dyna_robot.analysis``."""
