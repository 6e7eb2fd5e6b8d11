"""One analysis of one 3R chain: the workspace protocol (DH closed form or any URDF chain), the half-section, the
singular curves, the squares, the regular workspace and the RDW, posture rules, topology, and the text report."""
