"""The registry of controller families: name -> (parameter table, policy class)."""

from __future__ import annotations

from npc_ga.errors import ConfigError
from npc_ga.sim.controller import biped, mlp, simbicon

# 'biped' drives any robot through its biped map (mapped.py runs its episodes, and builds its policy)
FAMILY_TABLES = {
    "simbicon": (simbicon.PARAMETERS, simbicon.SimbiconPolicy),
    "mlp": (mlp.PARAMETERS, mlp.MlpPolicy),
    "biped": (biped.PARAMETERS, biped.BipedPolicy),
}


def family(name: str):
    """Return (parameter table, policy class) of family `name`.

    Raises:
        ConfigError: an unknown family.
    """
    if name not in FAMILY_TABLES:
        raise ConfigError("controller.family", name, f"one of {tuple(FAMILY_TABLES)}")
    return FAMILY_TABLES[name]
