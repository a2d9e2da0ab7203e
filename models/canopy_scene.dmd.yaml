# The canopy on its stand. The mobile robot is added in code (diagrams/station.py), since
# the `ft_sensor` weld needs a name that model directives cannot give.
directives:
- add_model:
    name: canopy
    file: package://mobile_osf/canopy.sdf
- add_frame:
    name: canopy_origin
    X_PF:
      base_frame: world
      translation: [0.0, 0.0, 0.45]
- add_weld:
    parent: canopy_origin
    child: canopy::canopy
