# The flat compliant table for the force-tracking experiments.
directives:
- add_model:
    name: table
    file: package://mobile_osf/table.sdf
- add_frame:
    name: table_origin
    X_PF:
      base_frame: world
      translation: [0.0, 0.0, 0.62]
- add_weld:
    parent: table_origin
    child: table::table
