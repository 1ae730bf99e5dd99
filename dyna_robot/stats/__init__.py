"""Statistics over runs, below the analysis and the experiments that use them: paired and
independent differences with their bootstrap stream (``paired``) and the 95% intervals
every verdict is decided on (``intervals``)."""
