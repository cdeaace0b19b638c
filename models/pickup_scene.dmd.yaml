# The pick-up scene: a table whose top is the world z = 0 plane (the Panda's
# base is welded at the world origin, on the table top, by
# edmps_drake.systems.panda.AddPanda), one blue and three yellow bottles
# standing on it in front of the robot (+x); the yellow ones are numbered 1..3
# like the pick-up targets yellow_1..3; the floor 0.75 m below the table top.  Bottle poses are the default
# free-body poses: override them in code with plant.SetFreeBodyPose or via
# edmps_drake.systems.scene.AddPickupScene(bottle_placements=...).
# Needs the package `edmps_drake_models` (models/package.xml) in the parser's
# package map.
directives:
- add_model:
    name: table
    file: package://edmps_drake_models/table.sdf
- add_weld:
    parent: world
    child: table::table_top
    X_PC:
      translation: [0.3, 0.0, 0.0]
# The floor, 0.75 m below the table top (a table's usual height): a dropped
# bottle comes to rest on it.
- add_model:
    name: floor
    file: package://edmps_drake_models/floor.sdf
- add_weld:
    parent: world
    child: floor::floor_top
    X_PC:
      translation: [0.3, 0.0, -0.75]
- add_model:
    name: bottle_blue
    file: package://edmps_drake_models/bottle_blue.sdf
    default_free_body_pose:
      bottle:
        translation: [0.55, 0.0, 0.0]
- add_model:
    name: bottle_yellow_1
    file: package://edmps_drake_models/bottle_yellow.sdf
    default_free_body_pose:
      bottle:
        translation: [0.5, 0.2, 0.0]
- add_model:
    name: bottle_yellow_2
    file: package://edmps_drake_models/bottle_yellow.sdf
    default_free_body_pose:
      bottle:
        translation: [0.6, -0.2, 0.0]
- add_model:
    name: bottle_yellow_3
    file: package://edmps_drake_models/bottle_yellow.sdf
    default_free_body_pose:
      bottle:
        translation: [0.7, 0.1, 0.0]
