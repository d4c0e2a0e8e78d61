"""The humans of a human-in-the-loop experiment: the protocol, the parametric simulated human and its
parameters, device profiles, demonstrators, and real keyboard / gamepad humans (``human_models.devices``,
needs pygame)."""

from human_models.demonstrator import AlwaysIntervene, SimulatedDemonstrator, WarmStartHuman, make_demonstrator
from human_models.params import PARAM_NAMES, PARAMS, PROFILE_NAMES, HumanParams
from human_models.profiles import PROFILES, make_profile
from human_models.protocol import (
    Attending,
    Decision,
    Expert,
    Human,
    HumanBase,
    Interruptible,
    NoHuman,
    StopRequested,
    ViolationOracle,
)
from human_models.simulated import SimulatedHuman, make_simulated_human

__all__ = [
    "PARAMS",
    "PARAM_NAMES",
    "PROFILES",
    "PROFILE_NAMES",
    "AlwaysIntervene",
    "Attending",
    "Interruptible",
    "Decision",
    "Expert",
    "Human",
    "HumanBase",
    "HumanParams",
    "NoHuman",
    "SimulatedDemonstrator",
    "SimulatedHuman",
    "StopRequested",
    "ViolationOracle",
    "WarmStartHuman",
    "make_demonstrator",
    "make_profile",
    "make_simulated_human",
]
