# The suite agents of issue 12: PPO trained on each family's train split with every level mixed
# (easy, medium, hard), and a generalist over every family, 5 training seeds each (20 runs).
#
#   auvbench sweep sweeps/suites.yaml --runs runs/suites-agents --jobs 2
#
# The tasks (auvbench/envs/splits.py, MixedFamilyTask): <Family>Family-mixed draws a level, then
# a training scene of that family and level, at every reset; AllFamilies-mixed draws the family
# too. They train in the paper's jet (paper-jet, the centre of the suites' axes), with exact
# sonar and the paper's vehicle: the other current, sensing and vehicle regimes of the suites
# are conditions they never trained in. Validation (checkpoint choice, early stop) plays the
# families' validation scenes and the learning curve their test scenes, never a training
# scene (auvbench.agents.venvs.held_out_task).
#
# Budget: the same rules as the paper-task agents (auvbench/agents/hyperparams.yaml, default
# section): at most 1,000,000 steps, validation on 20 episodes every 20,000 steps, the best
# validated checkpoint exported, early stop after two validations at 100%.
#
# Chunks: a rerun of the same command reuses every finished run and resumes an interrupted one
# from its latest checkpoint (a killed PPO run resumes to the same agent), so the sweep can be
# stopped and started again. Afterwards, export the agents to models/suites/<family>/seed<k>/
# and models/suites/all/seed<k>/ (what `auvbench reproduce` evaluates on the suites):
#   python -c "from auvbench.experiments import suites, sweep; suites.export_suite_agents(
#     'runs/suites-agents', sweep.read_sweep('sweeps/suites.yaml'), 'models/suites')"
tasks: [GNRONFamily-mixed, UTrapFamily-mixed, ClutterFamily-mixed, AllFamilies-mixed]
seeds: 5
algos: [ppo]
vec: native
