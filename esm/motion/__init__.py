"""Motion: a verified system and a gait file → the timed run → the legs' poses per frame → the
scene to draw. `kinematics` stands alone: it imports no other stage."""
