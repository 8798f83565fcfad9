"""What ``biped-adrc bench`` measures, each figure beside its peer in one run (the machines'
speed moves from day to day, so a figure alone says little):

- speed.py: the figures below taken with their repeats interleaved, each beside its peer;
- ticks.py: one control tick (the loop's own Tick) against the bare Pinocchio + numpy calls
  it cannot avoid, and the paper scenario end to end;
- physics.py: one physics step, Python and compiled, against MuJoCo's (mujoco_twin.py);
- pacing.py: the machine's pacing floor, the realtime Pacer with empty ticks;
- tuners.py: the certificates' solve times.

The command line (apps/bench.py) parses and prints; everything measured is here.
"""
