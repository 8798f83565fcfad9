"""The CAN backend: MIT mini-cheetah / T-motor AK actuators over python-can (docs/can.md)."""
