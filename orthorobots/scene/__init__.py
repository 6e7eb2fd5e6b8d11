"""The 3D scene (meshcat): pure geometry of meshes and motion, the page and its panel, the loopback server."""
