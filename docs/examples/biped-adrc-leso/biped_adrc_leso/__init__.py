"""A linear extended state observer for biped-adrc (entry point ``leso``)."""

from .leso import LinearESO, LinearESOParams

__all__ = ["LinearESO", "LinearESOParams"]
