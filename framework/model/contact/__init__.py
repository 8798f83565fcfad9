"""Ground contact models for the plant (the paper's switched tip forces F, section 2).

A scenario's ``[contact]`` table picks one by ``model`` and gives its parameters:

    [contact]
    model = "compliant"      # "compliant" (default) | "rigid" | "none"
    stiffness = 5.0e4
"""

from __future__ import annotations

from ...core.errors import ConfigError
from ...core.params import build
from ..robot import Robot
from .base import ContactModel
from .compliant import CompliantContact
from .none import NoContact
from .rigid import RigidContact

MODELS: dict[str, type[ContactModel]] = {
    "compliant": CompliantContact,
    "rigid": RigidContact,
    "none": NoContact,
}


def contact_params(table: dict | None, where: str = "[contact]"):
    """(the model class, its Params) of a ``[contact]`` table: ``model`` (default "compliant")
    and that model's parameters."""
    table = dict(table or {})
    name = table.pop("model", "compliant")
    if not isinstance(name, str) or name not in MODELS:
        raise ConfigError(f"key 'model' = {name!r} is not allowed; allowed: {', '.join(map(repr, MODELS))}", where)
    cls = MODELS[name]
    allowed = ["model", *sorted(cls.Params.__dataclass_fields__)]
    unknown = sorted(set(table) - set(allowed))
    if unknown:   # checked here: build() would drop a 'name' silently and not list 'model'
        raise ConfigError(f"unknown key '{unknown[0]}' for model '{name}'; allowed: {', '.join(allowed)}", where)
    return cls, build(cls.Params, table, where)


def make_contact(table: dict | None, robot: Robot, where: str = "[contact]") -> ContactModel:
    """The contact model named by ``table['model']`` (default "compliant") for ``robot``."""
    cls, params = contact_params(table, where)
    return cls(params, robot)


__all__ = ["ContactModel", "CompliantContact", "RigidContact", "NoContact", "MODELS", "contact_params", "make_contact"]
