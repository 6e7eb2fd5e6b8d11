"""The robot: a design's DH lengths, families and parameter spaces, its URDF and Pinocchio model, forward kinematics,
Jacobians, conditioning and all inverse-kinematic solutions (the first stage of the pipeline)."""
