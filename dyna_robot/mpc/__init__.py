"""Model-predictive control with the learned world model (issue 8): ``planners`` (random
shooting, CEM) and ``agent`` (the planner as the Dyna loop's learner)."""
