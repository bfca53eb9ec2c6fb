# New-scene generalization: clutter, counter and wall textures, colours, lighting and a
# drifting camera (RAD paper, axis 3). Every trial shows 2 or 3 of the everyday distractors
# of all suites plus 1 or 2 pieces of new-scene clutter (sponge, soda can, mug, milk carton,
# rubber duck), 3 to 5 in all (1 to 3 where a plate fills the basin), in the sink camera's
# view; the clutter toys and the textures appear in no other suite.
# References: img/RT-H/ce.png (seen in human data) and img/RT-H/gen.png (unseen).
suite: new_scene
defaults:
  axis: new_scene
  split: unseen
  max_steps: 60
  distractors: [2, 3]
  scene:
    distractors: [clutter, kitchen, toys]
    distractor_count: [1, 2]
    counter_textures: [textures/gravel.png, textures/grass.png]
    wall_textures: [textures/brick.png]
    counter_colours: [[0.76, 0.60, 0.42], [0.55, 0.55, 0.58], [0.90, 0.90, 0.88], [0.35, 0.25, 0.20]]
    wall_colours: [[0.85, 0.85, 0.82], [0.60, 0.70, 0.80], [0.80, 0.70, 0.55]]
    light_intensity: [0.6, 1.3]
    light_azimuth: [-60, 60]
    camera_jitter: { position: 0.004, rotation: 1.5 }
tasks:
  - id: pick_up_milk
    version: 3
    split: seen_in_human_data
    instruction: pick up the milk
    objects:
      milk: { id: milk, role: source, at: sink_front }
    scoring: pick
    reference: { source: "RAD paper, img/RT-H/ce.png", trials: 10, scores: { ECoT: 3, ECoT-GT: 3, RAD-A: 5, RAD: 5 } }

  - id: pick_up_tape_new_scene
    version: 3
    split: seen_in_human_data
    instruction: pick up the tape
    objects:
      tape: { id: tape, role: source, at: sink }
    scoring: pick
    reference: { source: "RAD paper, img/RT-H/ce.png", trials: 10, scores: { ECoT: 1, ECoT-GT: 2, RAD-A: 2, RAD: 5 } }

  - id: put_potato_next_to_plushie
    version: 3
    split: seen_in_human_data
    instruction: put the potato next to the plushie
    objects:
      potato: { id: potato, role: source, at: sink_front }
      plushie: { id: plushie_large, role: reference, at: counter_view }
    scoring: place_next_to
    reference: { source: "RAD paper, img/RT-H/ce.png", trials: 10, scores: { ECoT: 3, ECoT-GT: 1, RAD-A: 4, RAD: 5 } }

  - id: put_carrot_on_plate_new_scene
    version: 3
    distractors: [0, 1]   # the plate fills the basin: 1 to 3 toys in view
    instruction: put the carrot on the plate
    objects:
      carrot: { id: carrot, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place
    reference: { source: "RAD paper, img/RT-H/gen.png", trials: 10, scores: { ECoT: 4, RAD: 6 } }

  - id: put_bottle_on_book
    version: 3
    instruction: put the bottle on the book
    objects:
      bottle: { id: bottle, role: source, at: sink_front }
      book: { id: book, role: target, at: { region: counter_view, yaw: [-30, 30] } }
    scoring: pick_and_place
    reference: { source: "RAD paper, img/RT-H/gen.png", trials: 10, scores: { ECoT: 0, RAD: 4 } }

  - id: pick_up_cup_in_clutter
    version: 3
    instruction: pick up the cup
    objects:
      cup: { id: cup_small, role: source, at: sink_front }
    scoring: pick
    distractors: [1, 2]
    scene:
      distractors: [clutter]
      distractor_count: [2, 3]
      counter_textures: [textures/gravel.png, textures/grass.png]
      wall_textures: [textures/brick.png]
      light_intensity: [0.6, 1.3]
      light_azimuth: [-60, 60]
      camera_jitter: { position: 0.004, rotation: 1.5 }

  - id: put_potato_on_plate_among_toys
    version: 3
    distractors: [0, 1]   # the plate fills the basin: 1 to 3 toys in view
    instruction: put the potato on the plate
    objects:
      potato: { id: potato, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place
    scene:
      distractors: [toys]
      distractor_count: [1, 2]
      counter_textures: [textures/gravel.png, textures/grass.png]
      wall_textures: [textures/brick.png]
      light_intensity: [0.5, 0.8]
      light_azimuth: [-60, 60]
      camera_jitter: { position: 0.004, rotation: 1.5 }

  - id: put_salt_on_plate_in_kitchen
    version: 3
    distractors: [0, 1]   # the plate fills the basin: 1 to 3 toys in view
    instruction: put the salt on the plate
    objects:
      salt: { id: salt, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place
    scene:
      distractors: [kitchen]
      distractor_count: [1, 2]
      counter_textures: [textures/gravel.png, textures/grass.png]
      wall_textures: [textures/brick.png]
      light_intensity: [0.6, 1.3]
      light_azimuth: [-60, 60]
      camera_jitter: { position: 0.004, rotation: 1.5 }

  - id: put_eggplant_in_sink_new_scene
    version: 3
    instruction: put the eggplant in the sink
    max_steps: 120
    objects:
      eggplant: { id: eggplant, role: source, at: counter_view }
    scoring: place_in

  - id: pick_up_green_block_dim_light
    version: 3
    instruction: pick up the green block
    objects:
      block: { id: green_cube, role: source, at: sink_front }
    scoring: pick
    scene:
      distractors: [clutter, kitchen, toys]
      distractor_count: [1, 2]
      counter_textures: [textures/gravel.png]
      wall_textures: [textures/brick.png]
      counter_colours: [[0.30, 0.30, 0.32]]
      light_intensity: [0.3, 0.5]
      light_azimuth: [-60, 60]
      camera_jitter: { position: 0.004, rotation: 1.5 }
