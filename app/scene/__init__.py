"""The 3-D scene: the arms, their poses, the camera's framing and the instruments."""
