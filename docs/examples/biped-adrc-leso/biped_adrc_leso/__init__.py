"""A linear extended state observer for biped-adrc (entry point ``leso``), and two transports:
a simulator behind RC-filtered sensors (``lowpass-sim``) and a datagram device (``udp``)."""

from .leso import LinearESO, LinearESOParams
from .lowpass_sim import LowPassParams, LowPassSim
from .udp_device import UdpDevice, UdpParams

__all__ = ["LinearESO", "LinearESOParams", "LowPassSim", "LowPassParams", "UdpDevice", "UdpParams"]
