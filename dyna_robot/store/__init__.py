"""Saved state below the agents and the report's core, so both can write it without
importing the top layer (``infra/``): checkpoints of a run (``checkpoint``) as data only
(``data_state``), output folders and their locks (``output``), and file opening that
refuses planted links (``no_follow``)."""
