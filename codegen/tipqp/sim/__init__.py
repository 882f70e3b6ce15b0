"""`tipqp simulate`: the planner's motion in a MuJoCo contact simulation (docs/simulation.md).

MuJoCo is the optional extra `sim` (`pip install -e '.[sim]'`); nothing here imports it at
module level except the modules that build and step the simulation.
"""
