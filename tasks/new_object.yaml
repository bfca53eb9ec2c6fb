# New-object generalization: objects never seen in the robot data (RAD paper, axis 2).
# References: img/RT-H/ce.png (seen in human data), img/RT-H/gen.png (unseen), and Table I
# (cross-environment, img/RT-H/cross.png: ECoT, RAD, ECoT-GT).
suite: new_object
defaults:
  axis: new_object
  split: unseen
  max_steps: 60
tasks:
  - id: pick_up_cup
    version: 3
    split: seen_in_human_data
    instruction: pick up the cup
    objects:
      cup: { id: cup_small, role: source, at: sink_front }
    scoring: pick
    reference: { source: "RAD paper, img/RT-H/ce.png", trials: 10, scores: { ECoT: 3, ECoT-GT: 3, RAD-A: 5, RAD: 6 } }

  - id: pick_up_tape
    version: 3
    split: seen_in_human_data
    instruction: pick up the tape
    objects:
      tape: { id: tape, role: source, at: sink }
    scoring: pick
    reference: { source: "RAD paper, img/RT-H/ce.png", trials: 10, scores: { ECoT: 2, ECoT-GT: 3, RAD-A: 5, RAD: 4 } }

  - id: pick_up_cup_unseen
    version: 3
    instruction: pick up the cup
    objects:
      cup: { id: cup_small, role: source, at: sink_front }
    scoring: pick
    reference: { source: "RAD paper, img/RT-H/gen.png", trials: 10, scores: { ECoT: 4, RAD: 6 } }

  - id: pick_up_bowl
    version: 3
    instruction: pick up the bowl
    objects:
      bowl: { id: bowl, role: source, at: sink }
    scoring: pick
    reference: { source: "RAD paper, img/RT-H/gen.png", trials: 10, scores: { ECoT: 2, RAD: 4 } }

  - id: pick_up_tape_unseen
    version: 3
    instruction: pick up the tape
    objects:
      tape: { id: tape, role: source, at: sink }
    scoring: pick
    reference: { source: "RAD paper, img/RT-H/gen.png", trials: 10, scores: { ECoT: 1, RAD: 1 } }

  - id: pick_up_plushie
    version: 3
    instruction: pick up the plushie
    objects:
      plushie: { id: plushie, role: source, at: counter_view }
    scoring: pick
    reference: { source: "RAD paper, img/RT-H/gen.png", trials: 10, scores: { ECoT: 1, RAD: 4 } }

  - id: pick_up_tiger
    version: 3
    instruction: pick up the tiger
    objects:
      tiger: { id: tiger, role: source, at: sink_front }
    scoring: pick
    reference: { source: "RAD paper, Table I (cross-environment)", trials: 10, scores: { ECoT: 3, RAD: 3, ECoT-GT: 3 } }

  - id: pick_up_controller
    version: 3
    instruction: pick up the controller
    objects:
      controller: { id: controller, role: source, at: counter_view }
    # The paper grants 0.5 for a grasp that slips: the controller's payload is high.
    scoring: pick_or_slip
    reference: { source: "RAD paper, Table I (cross-environment)", trials: 10, scores: { ECoT: 2, RAD: 3.5, ECoT-GT: 2 } }

  - id: put_sushi_on_book
    version: 3
    instruction: put the sushi on the book
    objects:
      sushi: { id: sushi, role: source, at: sink_front }
      book: { id: book, role: target, at: { region: counter_view, yaw: [-30, 30] } }
    scoring: pick_and_place
    reference: { source: "RAD paper, Table I (cross-environment)", trials: 10, scores: { ECoT: 4.5, RAD: 6.5, ECoT-GT: 5 } }

  - id: pick_up_banana
    version: 3
    instruction: pick up the banana
    objects:
      banana: { id: banana, role: source, at: counter_view }
    scoring: pick

  - id: pick_up_corn
    # v3: the corn starts in the basin, lying across it (along it, it rolls down the floor's
    # slope). The front compartment is 65 mm wide and the open fingers span 62 mm, so a 36 mm
    # corn lying there could not be grasped from above (v2).
    version: 3
    instruction: pick up the corn
    objects:
      corn: { id: corn, role: source, at: { region: sink, yaw: [75, 105] } }
    scoring: pick
