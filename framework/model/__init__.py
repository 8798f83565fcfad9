"""The robot and the world it is simulated in: ground truth, which only a simulating transport sees.

- ``robot``: a URDF through Pinocchio (CRBA, RNEA, ABA, the tips' kinematics), in the declared
  coordinate order; ``input_gain`` (g(q) of eq. 5) and ``limits`` (the saturation, eq. 6);
- ``plant``: the simulated robot, fixed-step RK4 (section 8) over a ``contact`` model
  (compliant, rigid, none);
- ``perturbation``, ``push``, ``fall``: the plant built otherwise than the nominal model, forces
  on it, and when it has fallen;
- ``actuators``: models of what drives the joints (the DC motor of the Brat's boards);
- ``mjcf``: the same robot written for MuJoCo.
"""
