"""The muscled wearer of ExoArm-v1 / ExoArmResidual-v1 (``human_options={"wearer": "myoarm"}``; docs/design.md,
"The muscled wearer (myoarm)"): MyoSuite's right arm (the optional package ``myo-sim``) composed with the exo
(``compose_myoarm``), strapped in at the torque-driven wearer's cuffs and handle, its 63 muscles driven by static
optimisation of the intent's joint torques (``static_opt``). Importing this package does not import myo-sim."""

from exo_gym.myoarm.compose import MYO_COORDINATES, MyoChain, compose_myoarm, myo_sim_problem
from exo_gym.myoarm.static_opt import (
    Activations,
    moment_matrix,
    muscle_gain_bias,
    solve_activations,
    solve_activations_reference,
)
from exo_gym.myoarm.wearer import MyoArmWearer, myo_ik, myoarm_config

__all__ = [
    "MYO_COORDINATES",
    "Activations",
    "MyoArmWearer",
    "MyoChain",
    "compose_myoarm",
    "moment_matrix",
    "muscle_gain_bias",
    "myo_ik",
    "myo_sim_problem",
    "myoarm_config",
    "solve_activations",
    "solve_activations_reference",
]
