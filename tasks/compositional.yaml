# Compositional generalization: known objects in new combinations (RAD paper, axis 1).
# Real-robot references: RAD paper figures img/RT-H/ce.png (seen in human data: ECoT, ECoT-GT,
# RAD-A, RAD) and img/RT-H/gen.png (unseen: ECoT, RAD); successes out of 10 with 0.5 credit for
# picking but placing wrong. See tasks/README.md for the language.
suite: compositional
defaults:
  axis: compositional
  split: seen_in_human_data
  max_steps: 60
tasks:
  - id: put_bottle_on_plate
    version: 3
    instruction: put the bottle on the plate
    objects:
      bottle: { id: bottle, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place
    reference: { source: "RAD paper, img/RT-H/ce.png", trials: 10, scores: { ECoT: 3, ECoT-GT: 4, RAD-A: 7, RAD: 7 } }

  - id: put_potato_on_plate
    version: 3
    instruction: put the potato on the plate
    objects:
      potato: { id: potato, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place
    reference: { source: "RAD paper, img/RT-H/ce.png", trials: 10, scores: { ECoT: 6, ECoT-GT: 5, RAD-A: 8, RAD: 7 } }

  - id: put_cupcake_on_rack
    version: 3
    instruction: put the cupcake on the rack
    objects:
      cupcake: { id: cupcake, role: source, at: sink_front }
      rack: { id: rack, role: target, at: { region: counter_view, yaw: [-15, 15] } }
    scoring: pick_and_place
    reference: { source: "RAD paper, img/RT-H/ce.png", trials: 10, scores: { ECoT: 6, ECoT-GT: 7, RAD-A: 7, RAD: 6 } }

  - id: put_salt_on_pizza
    version: 3
    split: unseen
    instruction: put the salt on the pizza
    objects:
      salt: { id: salt, role: source, at: sink_front }
      pizza: { id: pizza, role: target, at: sink }
    scoring: pick_and_place
    reference: { source: "RAD paper, img/RT-H/gen.png", trials: 10, scores: { ECoT: 2, RAD: 2 } }

  - id: put_sushi_on_rack
    version: 3
    split: unseen
    instruction: put the sushi on the rack
    objects:
      sushi: { id: sushi, role: source, at: sink_front }
      rack: { id: rack, role: target, at: { region: counter_view, yaw: [-15, 15] } }
    scoring: pick_and_place
    reference: { source: "RAD paper, img/RT-H/gen.png", trials: 10, scores: { ECoT: 4, RAD: 3 } }

  - id: put_green_bottle_on_plate
    version: 3
    split: unseen
    instruction: put the green bottle on the plate
    objects:
      green_bottle: { id: green_bottle, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place
    reference: { source: "RAD paper, img/RT-H/gen.png", trials: 10, scores: { ECoT: 1, RAD: 2 } }

  - id: put_vegetables_in_sink
    version: 3
    split: unseen
    instruction: put the vegetables in the sink
    max_steps: 120
    objects:
      carrot: { id: carrot, role: source, at: counter_view }
      eggplant: { id: eggplant, role: source, at: counter_view }
    # One vegetable in the sink earns half; both, full credit (carrot first, then eggplant).
    scoring:
      stages:
        - { name: picked, when: { lifted: { object: carrot, height: 0.03 } }, credit: 0.25 }
        - { name: one_in_sink, when: { in: { object: carrot, container: sink } }, credit: 0.5 }
        - name: both_in_sink
          all:
            - { in: { object: carrot, container: sink } }
            - { in: { object: eggplant, container: sink } }
          credit: 1.0
    reference: { source: "RAD paper, img/RT-H/gen.png", trials: 10, scores: { ECoT: 2, RAD: 4 } }

  - id: put_eggplant_in_sink
    version: 3
    split: unseen
    instruction: put the eggplant in the sink
    max_steps: 120
    objects:
      eggplant: { id: eggplant, role: source, at: counter_view }
    scoring: place_in

  - id: stack_green_block_on_yellow_block
    version: 3
    split: unseen
    instruction: put the green block on the yellow block
    objects:
      green_block: { id: green_cube, role: source, at: sink_front }
      yellow_block: { id: yellow_cube, role: target, at: sink }
    scoring: pick_and_place

  - id: put_spoon_on_towel
    version: 3
    split: unseen
    instruction: put the spoon on the towel
    objects:
      spoon: { id: spoon, role: source, at: counter_view }
      towel: { id: cloth, role: target, at: sink }
    scoring: pick_and_place
