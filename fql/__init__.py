"""fql: footstep planning for a biped by fuzzy Q-learning (Sabourin et al., ICINCO 2008).

The simulator (:mod:`fql.model.env`), the fuzzy inference system (:mod:`fql.model.fis`), the batched
fuzzy Q-learning agent and trainer (:mod:`fql.model.agent`, :mod:`fql.model.train`), greedy policies
(:mod:`fql.model.policy`) and the paper's protocols (:mod:`fql.model.protocols`).
"""

from fql.model.config import PAPER, FQLConfig
from fql.model.env import OUTCOMES, BatchStepOverEnv, StepOverEnv, simulate_sequence
from fql.model.fis import RuleBase, StrongPartition
from fql.model.policy import GreedyPlanner
from fql.model.protocols import (
                           TrainedAgents,
                           evaluate_agents,
                           random_velocity_trials,
                           success_rate,
                           test_velocities,
                           trace_episode,
                           train_agents,
)
from fql.model.vector_env import ENV_ID, StepOverVectorEnv, register_envs
from fql.model.velocity import ConstantVelocity, NoisyVelocity, UniformConstantVelocity
from fql.storage.model_files import SavedModels, load_models, save_models

__all__ = [
    "PAPER", "FQLConfig", "OUTCOMES", "BatchStepOverEnv", "StepOverEnv", "simulate_sequence",
    "RuleBase", "StrongPartition", "SavedModels", "load_models", "save_models", "GreedyPlanner",
    "TrainedAgents", "evaluate_agents", "random_velocity_trials", "success_rate",
    "test_velocities", "trace_episode", "train_agents", "ConstantVelocity", "NoisyVelocity",
    "UniformConstantVelocity", "ENV_ID", "StepOverVectorEnv",
]
__version__ = "0.1.0"

register_envs()  # gymnasium.make("fql/StepOver-v0", ...)
