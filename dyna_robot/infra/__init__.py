"""The top layer, around the algorithms: an experiment script's command line and JSON
record (``experiment``), the verdict rules (``rules``), finding the scripts (``registry``),
the sweep runner (``sweep``), the ``dyna-robot`` command (``cli``), one house style for
figures (``plotting``) and GIFs (``animation``). Saved state is in ``dyna_robot.store`` and
statistics over runs in ``dyna_robot.stats``, below the core that uses them."""
