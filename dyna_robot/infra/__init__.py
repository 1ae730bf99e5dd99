"""The infrastructure around the algorithms: an experiment script's command line and JSON
record (``experiment``), the verdict rules (``rules``) and paired comparisons over seeds
(``paired``), finding the scripts (``registry``), the sweep runner (``sweep``), saved
state (``checkpoint``), the ``dyna-robot`` command (``cli``), one house style for figures
(``plotting``) and GIFs (``animation``)."""
