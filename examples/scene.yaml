# A custom scene for `auvbench plan --scene examples/scene.yaml` (keys: auvbench/envs/scenes.py).
name: MyScene
start: [0, 0, 0]        # m (x north, y east, z down)
goal: [18, 16, 10]      # m
randomize: false        # this very scene every episode
obstacles:
  - {type: Sphere, center: [9, 8, 5], radius: 1.5, influence: 3}
  - {type: Cuboid, center: [4, 10, 4], half_extents: [1, 2, 1], yaw: 0.5}
  - {type: UShape, center: [14, 2, 8], opening: [0, 1, 0], inner_width: 3}
current: {type: MeanderingJet, peak_speed: 0.5}
planner_params:         # the scripted planners' gains on this scene
  apf: {l1: 2.0, l2: 3.0, d_o: 3.0}
  mpf: {l1: 2.0, l2: 3.0, a: 0.5, d_o: 3.0}
