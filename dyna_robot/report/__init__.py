"""The report's own core, numpy only, read beside the report: the lookup-table Q of eq. (1)
and its gains (``tabular``), the Boltzmann choice (``policies``), the table and perfect
world models (``table_model``), the experience file (``experience``), the §4.1
representations (``encodings``), the §4.2 backprop network (``mlp``) and its experiments
(``model_fitting``), the network world model (``neural_model``) and its agents
(``neural_dyna``), the §5 network Q (``neural_q``), the parts put together (``agents``),
the trial-by-trial driver with saved state (``run_by_trial``), and what is measured
(``evaluation``, ``policy_map``)."""
