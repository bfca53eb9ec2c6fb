# sinkbench object catalog: every toy the Toy Sink task suites can place.
# Sizes are metres, masses kilograms. Object frames are normalised when loaded: the origin is the
# centre of the bottom of the shape's bounding box. A `grasp` hint marks objects that fit the
# WidowX gripper (open gap 0.052 m between the pads): `point` is where the fingers close, in the
# shape's own frame as written here (primitives are centred on their origin), `yaw` the closing direction (0 = along the object's y), `width` the object's width
# there. See README.md in this folder for where the numbers come from.
version: 1
objects:
  - id: carrot
    name: the orange carrot
    mass: 0.035
    shape: { mesh: { path: simpler_bridge/models/bridge_carrot_generated_modified/collision.obj } }
    look:
      colour: [0.93, 0.45, 0.10]
      mesh: simpler_bridge/models/bridge_carrot_generated_modified/textured.dae
      texture: simpler_bridge/models/bridge_carrot_generated_modified/Image_0.005.png
    grasp: { point: [0.0, 0.0, 0.0], width: 0.032 }
    source: "SimplerEnv bridge_carrot_generated_modified (bbox 0.115 x 0.032 x 0.038)"
  - id: eggplant
    name: the purple eggplant
    mass: 0.045
    shape: { mesh: { path: simpler_bridge/models/eggplant/collision.obj } }
    look:
      colour: [0.35, 0.15, 0.45]
      texture: simpler_bridge/models/eggplant/eggplanttexture.png
    grasp: { point: [0.0, 0.0, 0.0], width: 0.037 }
    source: "SimplerEnv eggplant (bbox 0.078 x 0.037 x 0.038)"
  - id: spoon
    name: the blue spoon
    mass: 0.02
    # Rocking losses Rapier lacks (the curved bowl on a rigid stand-in for cloth rocked for
    # seconds at the default 0.3 and never came to rest on the towel).
    angular_damping: 1.0
    shape: { mesh: { path: simpler_bridge/models/bridge_spoon_generated_modified/collision.obj } }
    look:
      colour: [0.20, 0.35, 0.80]
      mesh: simpler_bridge/models/bridge_spoon_generated_modified/textured.dae
      texture: simpler_bridge/models/bridge_spoon_generated_modified/Image_0.003.jpg
    grasp: { point: [0.0, 0.0, 0.0], width: 0.035 }
    source: "SimplerEnv bridge_spoon_generated_modified (bbox 0.14 x 0.035 x 0.026)"
  - id: plate
    name: the plate
    mass: 0.10
    # A flat disc rather than the mesh's hull: that hull's top is a shallow dome of ~800
    # facets on which round toys rock and wander off (the mesh is still what is drawn).
    shape: { cylinder: { radius: 0.055, height: 0.006 } }
    look:
      colour: [0.92, 0.92, 0.88]
      mesh: simpler_bridge/models/bridge_plate_objaverse_larger/textured.dae
      texture: simpler_bridge/models/bridge_plate_objaverse_larger/plate_texture.png
    source: "SimplerEnv bridge_plate_objaverse_larger (bbox 0.11 x 0.11 x 0.006), collision as a disc of that size"
  - id: green_cube
    name: the green block
    mass: 0.027
    shape: { box: { size: [0.03, 0.03, 0.03] } }
    look: { colour: [0.10, 0.70, 0.20], mesh: simpler_bridge/models/green_cube_3cm/textured.dae }
    grasp: { point: [0.0, 0.0, 0.0], width: 0.03 }
    source: "SimplerEnv green_cube_3cm, density 1000"
  - id: yellow_cube
    name: the yellow block
    mass: 0.027
    shape: { box: { size: [0.03, 0.03, 0.03] } }
    look: { colour: [0.95, 0.85, 0.10], mesh: simpler_bridge/models/yellow_cube_3cm/textured.dae }
    grasp: { point: [0.0, 0.0, 0.0], width: 0.03 }
    source: "SimplerEnv yellow_cube_3cm, density 1000"
  - id: cloth
    name: the towel
    mass: 0.033
    friction: 0.8
    shape: { mesh: { path: simpler_bridge/models/table_cloth_generated_shorter/collision.obj } }
    look:
      colour: [0.80, 0.75, 0.65]
      mesh: simpler_bridge/models/table_cloth_generated_shorter/textured.dae
      texture: simpler_bridge/models/table_cloth_generated_shorter/Image_0.001.jpg
    source: "SimplerEnv table_cloth_generated_shorter (0.1 x 0.1 x 0.01), a rigid stand-in for cloth"
  - id: cup_small
    name: the small cup
    mass: 0.02
    shape: { container: { radius: 0.022, height: 0.06, wall: 0.003, segments: 12 } }
    look: { colour: [0.85, 0.20, 0.20] }
    grasp: { point: [0.0, 0.0, 0.04], width: 0.044 }
    source: "toy tea-set cup, 44 mm across"
  - id: cup_large
    name: the large cup
    mass: 0.04
    shape:
      compound:
        parts:
          - shape: { container: { radius: 0.04, height: 0.09, wall: 0.004, segments: 16 } }
          - { shape: { box: { size: [0.03, 0.012, 0.05] } }, offset: [0.052, 0.0, 0.05] }
    look: { colour: [0.95, 0.95, 0.95] }
    grasp: { point: [0.055, 0.0, 0.065], width: 0.012 }
    source: "toy mug, 80 mm across: grasped by its 12 mm handle"
  - id: bowl
    name: the bowl
    mass: 0.06
    shape: { container: { radius: 0.06, height: 0.045, wall: 0.01, segments: 16 } }
    look: { colour: [0.95, 0.60, 0.70] }
    grasp: { point: [0.055, 0.0, 0.035], yaw: 1.5707963, width: 0.01 }
    source: "toy bowl, 120 mm across, 10 mm thick moulded rim: grasped by its rim"
  - id: bottle
    name: the bottle
    mass: 0.05
    shape: { cylinder: { radius: 0.02, height: 0.12 } }
    look: { colour: [0.85, 0.85, 0.95] }
    grasp: { point: [0.0, 0.0, 0.03], width: 0.04 }
    source: "toy bottle, 40 mm across, 120 mm tall"
  - id: green_bottle
    name: the green bottle
    mass: 0.05
    shape: { cylinder: { radius: 0.02, height: 0.12 } }
    look: { colour: [0.15, 0.60, 0.25] }
    grasp: { point: [0.0, 0.0, 0.03], width: 0.04 }
    source: "toy bottle, 40 mm across, 120 mm tall"
  - id: potato
    name: the potato
    mass: 0.06
    shape: { ellipsoid: { radii: [0.035, 0.022, 0.02] } }
    look: { colour: [0.70, 0.55, 0.35] }
    grasp: { point: [0.0, 0.0, 0.0], width: 0.044 }
    source: "toy potato, 70 x 44 x 40 mm"
  - id: cupcake
    name: the cupcake
    mass: 0.025
    shape:
      compound:
        parts:
          - { shape: { cylinder: { radius: 0.022, height: 0.025 } }, offset: [0.0, 0.0, 0.0125] }
          - { shape: { sphere: { radius: 0.022 } }, offset: [0.0, 0.0, 0.027] }
    look: { colour: [0.95, 0.70, 0.80] }
    grasp: { point: [0.0, 0.0, 0.022], width: 0.044 }
    source: "toy cupcake, 44 mm across"
  - id: salt
    name: the salt shaker
    mass: 0.04
    shape: { cylinder: { radius: 0.016, height: 0.07 } }
    look: { colour: [0.95, 0.95, 0.95] }
    grasp: { point: [0.0, 0.0, 0.015], width: 0.032 }
    source: "toy salt shaker, 32 mm across, 70 mm tall"
  - id: pizza
    name: the pizza slice
    mass: 0.02
    shape:
      compound:
        parts:
          - shape: { box: { size: [0.10, 0.024, 0.012] } }
          - { shape: { box: { size: [0.06, 0.03, 0.012] } }, offset: [-0.02, 0.025, 0.0], rpy: [0.0, 0.0, 0.35] }
          - { shape: { box: { size: [0.06, 0.03, 0.012] } }, offset: [-0.02, -0.025, 0.0], rpy: [0.0, 0.0, -0.35] }
    look: { colour: [0.95, 0.75, 0.30] }
    grasp: { point: [0.035, 0.0, 0.0], width: 0.024 }
    source: "toy pizza slice, 100 mm long, 12 mm thick; narrow at the tip"
  - id: sushi
    name: the sushi
    mass: 0.015
    shape: { box: { size: [0.05, 0.025, 0.022] } }
    look: { colour: [0.95, 0.45, 0.35] }
    grasp: { point: [0.0, 0.0, 0.0], width: 0.025 }
    source: "toy nigiri, 50 x 25 x 22 mm"
  - id: tape
    name: the roll of tape
    mass: 0.08
    shape: { ring: { outer_radius: 0.045, inner_radius: 0.03, height: 0.025, segments: 16 } }
    look: { colour: [0.75, 0.70, 0.60] }
    grasp: { point: [0.0375, 0.0, 0.0125], yaw: 1.5707963, width: 0.015 }
    source: "masking-tape roll, 90 mm across: grasped by its wall"
  - id: milk
    name: the milk carton
    mass: 0.06
    shape: { box: { size: [0.045, 0.045, 0.095] } }
    look: { colour: [0.95, 0.95, 1.0] }
    grasp: { point: [0.0, 0.0, 0.0225], width: 0.045 }
    source: "toy milk carton, 45 x 45 x 95 mm"
  - id: plushie
    name: the plushie
    mass: 0.03
    friction: 0.8
    angular_damping: 3.0
    shape: { ellipsoid: { radii: [0.035, 0.022, 0.035] } }
    look: { colour: [0.60, 0.40, 0.25] }
    grasp: { point: [0.0, 0.0, 0.0], width: 0.044 }
    source: "small plush toy, 70 x 44 x 70 mm (rigid approximation)"
  - id: plushie_large
    name: the large plushie
    mass: 0.2
    friction: 0.8
    angular_damping: 3.0
    shape: { ellipsoid: { radii: [0.10, 0.08, 0.10] } }
    look: { colour: [0.90, 0.80, 0.60] }
    source: "large plush toy used as a new-scene distractor (rigid approximation)"
  - id: book
    name: the book
    mass: 0.2
    shape: { box: { size: [0.15, 0.11, 0.02] } }
    look: { colour: [0.20, 0.30, 0.60] }
    source: "children's book, 150 x 110 x 20 mm"
  - id: rack
    name: the dish rack
    mass: 0.2
    shape:
      compound:
        parts:
          - shape: { box: { size: [0.15, 0.11, 0.008] } }
          - { shape: { box: { size: [0.15, 0.006, 0.045] } }, offset: [0.0, 0.052, 0.0] }
          - { shape: { box: { size: [0.15, 0.006, 0.045] } }, offset: [0.0, -0.052, 0.0] }
          - { shape: { box: { size: [0.006, 0.11, 0.045] } }, offset: [0.072, 0.0, 0.0] }
          - { shape: { box: { size: [0.006, 0.11, 0.045] } }, offset: [-0.072, 0.0, 0.0] }
    look: { colour: [0.98, 0.90, 0.55] }
    source: "the yellow dish rack of the Toy Sink (bridge_sink.png), toy-sized 150 x 110 x 45 mm"
  - id: pot
    name: the pot
    mass: 0.2
    shape:
      compound:
        parts:
          - shape: { container: { radius: 0.08, height: 0.09, wall: 0.004, segments: 20 } }
          - { shape: { box: { size: [0.06, 0.02, 0.01] } }, offset: [0.11, 0.0, 0.08] }
    look: { colour: [0.55, 0.55, 0.58] }
    source: "toy cooking pot, 160 mm across, with a handle; a new-scene distractor"
  - id: tiger
    name: the tiger
    mass: 0.03
    shape:
      compound:
        parts:
          - shape: { box: { size: [0.07, 0.03, 0.03] } }
          - { shape: { sphere: { radius: 0.016 } }, offset: [0.04, 0.0, 0.025] }
    look: { colour: [0.95, 0.55, 0.10] }
    grasp: { point: [-0.01, 0.0, 0.0], width: 0.03 }
    source: "tiger figurine, 86 x 32 x 41 mm"
  - id: controller
    name: the game controller
    mass: 0.2
    shape:
      compound:
        parts:
          - shape: { box: { size: [0.09, 0.045, 0.025] } }
          - { shape: { capsule: { radius: 0.015, length: 0.05 } }, offset: [0.04, 0.02, 0.01], rpy: [0.0, 0.0, 1.2] }
          - { shape: { capsule: { radius: 0.015, length: 0.05 } }, offset: [-0.04, 0.02, 0.01], rpy: [0.0, 0.0, -1.2] }
    look: { colour: [0.15, 0.15, 0.15] }
    grasp: { point: [0.0, 0.0, 0.0], width: 0.045 }
    source: "game controller, 0.2 kg: a high payload for the WidowX (the RAD paper gives 0.5 for a slipping grasp)"
  - id: corn
    name: the corn
    mass: 0.04
    angular_damping: 1.0
    shape: { ellipsoid: { radii: [0.06, 0.018, 0.018] } }
    look: { colour: [0.98, 0.85, 0.25] }
    grasp: { point: [0.0, 0.0, 0.0], width: 0.036 }
    source: "toy corn cob, 120 x 36 x 36 mm"
  - id: banana
    name: the banana
    mass: 0.05
    shape:
      compound:
        parts:
          - shape: { capsule: { radius: 0.017, length: 0.07 } }
          - { shape: { capsule: { radius: 0.016, length: 0.06 } }, offset: [0.05, 0.012, 0.0], rpy: [0.0, 0.0, 0.5] }
          - { shape: { capsule: { radius: 0.016, length: 0.06 } }, offset: [-0.05, 0.012, 0.0], rpy: [0.0, 0.0, -0.5] }
    look: { colour: [0.98, 0.88, 0.20] }
    grasp: { point: [0.0, 0.0, 0.0], width: 0.034 }
    source: "toy banana, 160 mm long, 34 mm thick"
  # New-scene clutter: toys that appear in no task's robot or human data and in no other
  # suite, so that a new scene's clutter is new (tasks/src/regions.rs, DISTRACTOR_SETS).
  - id: sponge
    name: the sponge
    mass: 0.01
    friction: 0.9
    shape: { box: { size: [0.06, 0.04, 0.02] } }
    look: { colour: [0.95, 0.85, 0.20] }
    grasp: { point: [0.0, 0.0, 0.0], width: 0.04 }
    source: "toy kitchen sponge, 60 x 40 x 20 mm; a new-scene distractor"
  - id: soda_can
    name: the soda can
    mass: 0.03
    shape: { cylinder: { radius: 0.02, height: 0.08 } }
    look: { colour: [0.80, 0.10, 0.12] }
    grasp: { point: [0.0, 0.0, 0.04], width: 0.04 }
    source: "toy soda can, 40 mm across, 80 mm tall; a new-scene distractor"
  - id: duck
    name: the rubber duck
    mass: 0.02
    shape:
      compound:
        parts:
          - { shape: { ellipsoid: { radii: [0.035, 0.025, 0.02] } }, offset: [0.0, 0.0, 0.02] }
          - { shape: { sphere: { radius: 0.016 } }, offset: [0.022, 0.0, 0.045] }
    look: { colour: [0.98, 0.80, 0.05] }
    grasp: { point: [0.0, 0.0, 0.02], width: 0.05 }
    source: "rubber duck, 70 x 50 x 60 mm; a new-scene distractor"
