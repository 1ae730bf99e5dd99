"""Analysis over finished robot runs, apart from the agents' substrate (``robot/``) that
produces them: scoring over seeds (``over_seeds``), learning curves over seeds
(``curves``), the collapse after success (``collapse``) and where failed trials end
(``failures``)."""
