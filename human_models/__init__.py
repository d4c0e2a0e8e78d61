"""The humans of a human-in-the-loop experiment: the protocol, the parametric simulated human,
device profiles, and real keyboard / gamepad humans (``human_models.devices``, needs pygame)."""

from human_models.profiles import PROFILES, make_profile
from human_models.protocol import Decision, Expert, Human, StopRequested, ViolationOracle
from human_models.simulated import SimulatedHuman, make_simulated_human

__all__ = [
    "PROFILES",
    "Decision",
    "Expert",
    "Human",
    "SimulatedHuman",
    "StopRequested",
    "ViolationOracle",
    "make_profile",
    "make_simulated_human",
]
