"""Robot descriptions shipped with biped-adrc (package data; see robot.resolve_urdf)."""
