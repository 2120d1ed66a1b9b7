"""The paper's published numbers, named once (docs/model.md §6).

Sabourin, Madani, Yu and Yan, "Footstep planning for biped robot based on fuzzy Q-learning
approach", ICINCO 2008. Every table, figure and test that sets a result of this project beside
the paper's imports the paper's value from here. Units: metres, seconds, success rates in %.
The paper reports one run per number.
"""

from __future__ import annotations

# ---- section 4.1, Table 1: "Rate success according to obstacle size" ----------------------
TABLE1_SUCCESS = {0.1: 65.6, 0.2: 31.3, 0.3: 21.7, 0.4: 4.8}  # %, per obstacle size L_obs (m)
TABLE1_SIZES = tuple(TABLE1_SUCCESS)  # m, the four obstacle sizes of Table 1

# ---- section 4.1, the text on Figure 3 -----------------------------------------------------
# "there is a threshold (0.12m/s approximately when L_obs = 0.2m) where our footstep planning
# never finds a solution"
FIGURE3_THRESHOLD = 0.12  # m/s, no success above it
FIGURE3_SIZE = 0.2  # m, the obstacle of Figure 3

# ---- section 4.1, the protocol behind Table 1 ----------------------------------------------
# "we trained the Q-matrix during 10000 episodes ... we test ... with 1000 velocity samples
# covering uniformly the input range [0, 0.4]m/s"
TRAINING_EPISODES = 10_000  # episodes per agent
TEST_VELOCITIES = 1000  # constant test velocities per agent

# ---- section 4.2, Table 2 and Figure 4 -----------------------------------------------------
TABLE2_SIZE, TABLE2_V = 0.2, 0.1  # m, m/s (constant): "v_obs = 0.1m/s and L_obs = 0.2m"
TABLE2_STEPS = (0.50, 0.22, 0.50, 0.45, 0.13, 0.50)  # m, L_step of steps 1-6

# ---- section 4.2, Table 3 and Figure 5 -----------------------------------------------------
# "the sum of a constant value which is equal to 0.1m/s and a random value included into
# [-0.1..0.1]m/s", obstacle 0.1 m
TABLE3_SIZE, TABLE3_BASE, TABLE3_AMPLITUDE = 0.1, 0.1, 0.1  # m, m/s, m/s
TABLE3_V_OBS = (0.14, 0.05, 0.16, 0.10, 0.16, 0.04)  # m/s, v_obs before steps 1-6
TABLE3_STEPS = (0.50, 0.23, 0.37, 0.44, 0.10, 0.50)  # m, L_step of steps 1-6

# ---- section 4.2, the text after Table 3 ---------------------------------------------------
# "For 1000 trials realized in the same conditions, the successes rate is equal to 85%
# approximatively"
RANDOM_SUCCESS = 85.0  # %, random velocity, L_obs = TABLE3_SIZE
RANDOM_TRIALS = 1000  # trials behind RANDOM_SUCCESS
