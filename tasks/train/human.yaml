# What the human-hand videos cover, per axis: the evaluation suites' seen_in_human_data tasks
# (copied here under their own ids, so their layouts differ from the evaluation's), plus other
# human-only tasks of the same axis. Never an unseen task: tests/tasks_training.rs checks that
# no task here has the instruction and objects of an unseen task, and that the new-object tasks
# show no object of the unseen new-object tasks. RAD-A trains on one axis: select with
# `--tasks` globs or by the task's axis (docs/datasets.md).
# Collect with: sinkbench collect --suite tasks/train/human.yaml --embodiment hand ...
suite: train_human
defaults:
  split: seen_in_human_data
  max_steps: 60
tasks:
  # Compositional axis: the suite's seen_in_human_data tasks, then human-only combinations.

  - id: human_put_bottle_on_plate
    version: 1
    axis: compositional
    instruction: put the bottle on the plate
    objects:
      bottle: { id: bottle, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: human_put_potato_on_plate
    version: 1
    axis: compositional
    instruction: put the potato on the plate
    objects:
      potato: { id: potato, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: human_put_cupcake_on_rack
    version: 1
    axis: compositional
    instruction: put the cupcake on the rack
    objects:
      cupcake: { id: cupcake, role: source, at: sink_front }
      rack: { id: rack, role: target, at: { region: counter_view, yaw: [-15, 15] } }
    scoring: pick_and_place

  - id: human_put_salt_on_towel
    version: 1
    axis: compositional
    instruction: put the salt on the towel
    objects:
      salt: { id: salt, role: source, at: sink_front }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  - id: human_put_sushi_on_pizza
    version: 1
    axis: compositional
    instruction: put the sushi on the pizza
    objects:
      sushi: { id: sushi, role: source, at: sink_front }
      pizza: { id: pizza, role: target, at: sink }
    scoring: pick_and_place

  - id: human_put_bottle_on_pizza
    version: 1
    axis: compositional
    instruction: put the bottle on the pizza
    objects:
      bottle: { id: bottle, role: source, at: sink_front }
      pizza: { id: pizza, role: target, at: sink }
    scoring: pick_and_place

  # New-object axis: the suite's seen_in_human_data tasks, then the same new objects (the cup
  # and the tape only: the unseen tasks' objects never appear) in other tasks.

  - id: human_pick_up_cup
    version: 1
    axis: new_object
    instruction: pick up the cup
    objects:
      cup: { id: cup_small, role: source, at: sink_front }
    scoring: pick

  - id: human_pick_up_tape
    version: 1
    axis: new_object
    instruction: pick up the tape
    objects:
      tape: { id: tape, role: source, at: sink }
    scoring: pick

  - id: human_put_cup_in_sink
    version: 1
    axis: new_object
    instruction: put the cup in the sink
    max_steps: 120
    objects:
      cup: { id: cup_small, role: source, at: { region: sink_front, yaw: [-30, 30] } }
    scoring: place_in

  - id: human_put_cup_on_plate
    version: 1
    axis: new_object
    instruction: put the cup on the plate
    objects:
      cup: { id: cup_small, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: human_put_cup_on_towel
    version: 1
    axis: new_object
    instruction: put the cup on the towel
    objects:
      cup: { id: cup_small, role: source, at: sink_front }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  # New-scene axis, in the new-scene suite's look: its seen_in_human_data tasks, then others.

  - id: human_pick_up_milk
    version: 1
    axis: new_scene
    instruction: pick up the milk
    scene: &new_scene_look
      distractors: [clutter, kitchen, toys]
      distractor_count: [1, 2]
      counter_textures: [textures/gravel.png, textures/grass.png]
      wall_textures: [textures/brick.png]
      counter_colours: [[0.76, 0.60, 0.42], [0.55, 0.55, 0.58], [0.90, 0.90, 0.88], [0.35, 0.25, 0.20]]
      wall_colours: [[0.85, 0.85, 0.82], [0.60, 0.70, 0.80], [0.80, 0.70, 0.55]]
      light_intensity: [0.6, 1.3]
      light_azimuth: [-60, 60]
      camera_jitter: { position: 0.004, rotation: 1.5 }
    distractors: [2, 3]
    objects:
      milk: { id: milk, role: source, at: sink_front }
    scoring: pick

  - id: human_pick_up_tape_new_scene
    version: 1
    axis: new_scene
    instruction: pick up the tape
    scene: *new_scene_look
    distractors: [2, 3]
    objects:
      tape: { id: tape, role: source, at: sink }
    scoring: pick

  - id: human_put_potato_next_to_plushie
    version: 1
    axis: new_scene
    instruction: put the potato next to the plushie
    scene: *new_scene_look
    distractors: [2, 3]
    objects:
      potato: { id: potato, role: source, at: sink_front }
      plushie: { id: plushie_large, role: reference, at: counter_view }
    scoring: place_next_to

  - id: human_put_cupcake_on_towel_new_scene
    version: 1
    axis: new_scene
    instruction: put the cupcake on the towel
    scene: *new_scene_look
    distractors: [0, 1]   # the towel fills the basin
    objects:
      cupcake: { id: cupcake, role: source, at: sink_front }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  - id: human_pick_up_carrot_new_scene
    version: 1
    axis: new_scene
    instruction: pick up the carrot
    scene: *new_scene_look
    distractors: [2, 3]
    objects:
      carrot: { id: carrot, role: source, at: sink_front }
    scoring: pick

  - id: human_put_sushi_in_sink_new_scene
    version: 1
    axis: new_scene
    instruction: put the sushi in the sink
    scene: *new_scene_look
    distractors: [2, 3]
    max_steps: 120
    objects:
      sushi: { id: sushi, role: source, at: sink_front }
    scoring: place_in
