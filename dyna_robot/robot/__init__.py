"""The shared robot layer that MBPO, MPC and Dreamer all build on and none of them owns:
the pymunk robot as the loop's world (``world``), the ensemble world models (``ensemble``,
``batched``, ``world_models``), the buffers (``replay``), the settings every robot agent
shares (``config``), the driver of one run with evaluation, metrics, checkpoints and the
NaN guard (``driver``), and many seeds of many agents (``multi_seed``)."""
