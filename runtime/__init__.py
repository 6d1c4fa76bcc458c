"""Online runtime: asset streaming, the sprite state machine and the renderer."""
