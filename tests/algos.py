"""The algorithm configurations the tests run through."""

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce

# (class, constructor kwargs): every rollout unit of every algorithm
CONFIGS = {
    "reinforce-episodes": (Reinforce, {}),
    "reinforce-steps": (Reinforce, {"n_steps": 64}),
    "gae-episodes": (GAEReinforce, {"n_episodes": 2}),
    "gae-steps": (GAEReinforce, {"n_steps": 64}),
    "1ac-offline": (OneStepActorCritic, {"online": False}),
    "1ac-online": (OneStepActorCritic, {"online": True}),
}
