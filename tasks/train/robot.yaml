# The robot training set: the tasks whose robot demonstrations the trained policies may see,
# sinkbench's stand-in for BridgeData V2. Built so that every evaluation axis stays unseen by
# the robot data (tests/tasks_training.rs checks it from this file):
#   - no object that the new-object suite introduces (tape, cup, bowl, tiger, plushie,
#     controller, banana, corn, book), and none of the new-scene clutter;
#   - none of the compositional suite's object-target combinations (its objects appear here
#     in other combinations);
#   - only the plain scene: no texture, lighting, clutter set or camera jitter.
# The everyday distractors are in view as everywhere (1 to 3 known toys per trial).
# Collect with: sinkbench collect --suite tasks/train/robot.yaml --embodiment robot ...
suite: train_robot
defaults:
  axis: compositional
  split: unseen
  max_steps: 60
tasks:
  - id: train_put_carrot_on_plate
    version: 1
    instruction: put the carrot on the plate
    objects:
      carrot: { id: carrot, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_carrot_on_towel
    version: 1
    instruction: put the carrot on the towel
    objects:
      carrot: { id: carrot, role: source, at: sink_front }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_eggplant_on_plate
    version: 1
    instruction: put the eggplant on the plate
    objects:
      eggplant: { id: eggplant, role: source, at: counter_view }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_eggplant_on_towel
    version: 1
    instruction: put the eggplant on the towel
    objects:
      eggplant: { id: eggplant, role: source, at: counter_view }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_spoon_on_plate
    version: 1
    instruction: put the spoon on the plate
    objects:
      spoon: { id: spoon, role: source, at: counter_view }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_green_block_on_plate
    version: 1
    instruction: put the green block on the plate
    objects:
      green_block: { id: green_cube, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_yellow_block_on_plate
    version: 1
    instruction: put the yellow block on the plate
    objects:
      yellow_block: { id: yellow_cube, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_yellow_block_on_green_block
    version: 1
    instruction: put the yellow block on the green block
    objects:
      yellow_block: { id: yellow_cube, role: source, at: sink_front }
      green_block: { id: green_cube, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_green_block_on_towel
    version: 1
    instruction: put the green block on the towel
    objects:
      green_block: { id: green_cube, role: source, at: sink_front }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_bottle_on_towel
    version: 1
    instruction: put the bottle on the towel
    objects:
      bottle: { id: bottle, role: source, at: sink_front }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_bottle_on_rack
    version: 1
    instruction: put the bottle on the rack
    objects:
      bottle: { id: bottle, role: source, at: sink_front }
      rack: { id: rack, role: target, at: { region: counter_view, yaw: [-15, 15] } }
    scoring: pick_and_place

  - id: train_put_green_bottle_on_towel
    version: 1
    instruction: put the green bottle on the towel
    objects:
      green_bottle: { id: green_bottle, role: source, at: sink_front }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_potato_on_rack
    version: 1
    instruction: put the potato on the rack
    objects:
      potato: { id: potato, role: source, at: sink_front }
      rack: { id: rack, role: target, at: { region: counter_view, yaw: [-15, 15] } }
    scoring: pick_and_place

  - id: train_put_potato_on_towel
    version: 1
    instruction: put the potato on the towel
    objects:
      potato: { id: potato, role: source, at: sink_front }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_cupcake_on_plate
    version: 1
    instruction: put the cupcake on the plate
    objects:
      cupcake: { id: cupcake, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_cupcake_on_towel
    version: 1
    instruction: put the cupcake on the towel
    objects:
      cupcake: { id: cupcake, role: source, at: sink_front }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_salt_on_plate
    version: 1
    instruction: put the salt on the plate
    objects:
      salt: { id: salt, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_salt_on_rack
    version: 1
    instruction: put the salt on the rack
    objects:
      salt: { id: salt, role: source, at: sink_front }
      rack: { id: rack, role: target, at: { region: counter_view, yaw: [-15, 15] } }
    scoring: pick_and_place

  - id: train_put_sushi_on_plate
    version: 1
    instruction: put the sushi on the plate
    objects:
      sushi: { id: sushi, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_sushi_on_towel
    version: 1
    instruction: put the sushi on the towel
    objects:
      sushi: { id: sushi, role: source, at: sink_front }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_carrot_on_pizza
    version: 1
    instruction: put the carrot on the pizza
    objects:
      carrot: { id: carrot, role: source, at: sink_front }
      pizza: { id: pizza, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_potato_on_pizza
    version: 1
    instruction: put the potato on the pizza
    objects:
      potato: { id: potato, role: source, at: sink_front }
      pizza: { id: pizza, role: target, at: sink }
    scoring: pick_and_place

  - id: train_put_potato_in_sink
    version: 1
    instruction: put the potato in the sink
    max_steps: 120
    objects:
      potato: { id: potato, role: source, at: sink_front }
    scoring: place_in

  - id: train_put_cupcake_in_sink
    version: 1
    instruction: put the cupcake in the sink
    max_steps: 120
    objects:
      cupcake: { id: cupcake, role: source, at: sink_front }
    scoring: place_in

  - id: train_put_spoon_in_sink
    version: 1
    instruction: put the spoon in the sink
    max_steps: 120
    objects:
      spoon: { id: spoon, role: source, at: counter_view }
    scoring: place_in

  - id: train_put_bottle_in_sink
    version: 1
    instruction: put the bottle in the sink
    max_steps: 120
    objects:
      bottle: { id: bottle, role: source, at: sink_front }
    scoring: place_in

  - id: train_put_green_block_in_sink
    version: 1
    instruction: put the green block in the sink
    max_steps: 120
    objects:
      green_block: { id: green_cube, role: source, at: sink_front }
    scoring: place_in

  - id: train_put_sushi_in_sink
    version: 1
    instruction: put the sushi in the sink
    max_steps: 120
    objects:
      sushi: { id: sushi, role: source, at: sink_front }
    scoring: place_in

  - id: train_put_salt_in_sink
    version: 1
    instruction: put the salt in the sink
    max_steps: 120
    objects:
      salt: { id: salt, role: source, at: sink_front }
    scoring: place_in

  - id: train_pick_up_carrot
    version: 1
    instruction: pick up the carrot
    objects:
      carrot: { id: carrot, role: source, at: sink_front }
    scoring: pick

  - id: train_pick_up_spoon
    version: 1
    instruction: pick up the spoon
    objects:
      spoon: { id: spoon, role: source, at: counter_view }
    scoring: pick

  - id: train_pick_up_bottle
    version: 1
    instruction: pick up the bottle
    objects:
      bottle: { id: bottle, role: source, at: sink_front }
    scoring: pick

  - id: train_pick_up_salt
    version: 1
    instruction: pick up the salt
    objects:
      salt: { id: salt, role: source, at: sink_front }
    scoring: pick

  - id: train_pick_up_potato
    version: 1
    instruction: pick up the potato
    objects:
      potato: { id: potato, role: source, at: sink }
    scoring: pick

  - id: train_pick_up_eggplant
    version: 1
    instruction: pick up the eggplant
    objects:
      eggplant: { id: eggplant, role: source, at: counter_view }
    scoring: pick

  - id: train_put_cupcake_next_to_pizza
    version: 1
    instruction: put the cupcake next to the pizza
    objects:
      cupcake: { id: cupcake, role: source, at: sink_front }
      pizza: { id: pizza, role: reference, at: sink }
    scoring: place_next_to
