"""Actuator models, shared by the simulator, the emulated boards and other engines.

- ``dc_motor``: a brushed DC motor behind a PWM bridge (duty in, torque out, back-EMF).
"""
