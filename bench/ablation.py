"""Leave-one-out ablation of a tuned entry on Hopper-v4: each change of the tuned entry undone alone.

Every variant is the tuned entry (``zoo_configs/<tuned>.yml``) with one key set back to the value of the
report's entry it derives from (``sb3_hopper.registry``), plus that entry and a few changes that were tried
and not adopted. Each variant is a ``reproduce`` folder (``OUT/<variant>/``: runs, table, curves);
``OUT/ablation.md`` and ``OUT/ablation.csv`` put them side by side, with the difference from the tuned entry.

    python bench/ablation.py gae_reinforce_tuned --out docs/results/ablation_gae_reinforce_100k

``--screen stability`` runs instead the tuned entry and the candidate fixes for its long runs (issue 16: a policy
that keeps what it learns), one change each, scored also by the final policy (the mean of the last 3
evaluations) and, with ``--diagnostics-freq``, measuring the updates (``diagnostics_ROW.png`` in each folder):

    python bench/ablation.py gae_reinforce_tuned --screen stability --out docs/results/stability_1m/gae_reinforce_tuned \
        --timesteps 1000000 --eval-freq 10000 --eval-episodes 10 --final-episodes 50 --diagnostics-freq 10000

The SAC entry's screen runs on the engine ``--sac-backend`` names (its ``report`` variant is ``sac_auto``):

    python bench/ablation.py sac_tuned --sac-backend sbx --timesteps 100000 --eval-freq 1000 --eval-episodes 20 \
        --final-episodes 50 --out docs/results/ablation_sac_100k

``--screen keep`` runs the task's own entry (``--env``) and the candidate changes of issue 48 (a run that ends at
PPO's level) and of issue 47 (SAC at 100k steps), one change each:

    python bench/ablation.py gae_reinforce_tuned --screen keep --env Walker2d-v4 \
        --out docs/results/keep_1m/Walker2d-v4/gae_reinforce_tuned --timesteps 1000000 --eval-freq 10000 \
        --eval-episodes 10 --final-episodes 50 --diagnostics-freq 10000 --seeds 0 1

All (variant, seed) runs share one pool of ``--workers`` processes (``reproduce``'s ``run_jobs``); a rerun
skips the runs already there.
"""

import argparse
import csv
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from sb3_hopper import registry
from sb3_hopper.callbacks import EVAL_ENVS
from sb3_hopper.experiments.protocol import Protocol
from sb3_hopper.experiments.report import FINAL_EVALUATIONS, KEPT, load_runs, write_diagnostics_plots, write_plot, write_table
from sb3_hopper.experiments.reproduce import run_jobs, start

# variant name -> (what it changes, the row it trains, its overrides of the row's entry)
Variant = tuple[str, str, dict[str, Any]]


def variants(tuned: str) -> dict[str, Variant]:
    """The variants of the ``tuned`` entry: itself, the report's entry, each tuned key undone, changes not adopted."""
    algo = registry.REGISTRY[tuned].derives_from
    assert algo is not None
    # The windowed REINFORCE entries share their keys but the critic's target (the order names the folders: undoN)
    gae_undo: dict[str, dict[str, Any]] = {
        "episodes (one env, one episode an update)": {"n_envs": 1, "n_steps": None},
        "no VecNormalize": {"normalize": False},
        "no advantage normalisation": {"normalize_advantage": False},
        "no gradient clipping": {"max_grad_norm": None},
        "critic fits the Monte-Carlo return": {"critic_target": "monte_carlo"},
        "actor learning rate 3e-4": {"learning_rate": 3e-4},
        "80 critic steps an update": {"n_critic_updates": 80},
    }
    undo: dict[str, dict[str, Any]] = {
        "gae_reinforce_tuned": gae_undo,
        "reinforce_nstep_tuned": {change: keys for change, keys in gae_undo.items() if "critic_target" not in keys},
        "reinforce_tuned": {
            "one episode an update": {"n_episodes": 1},
            **{change: keys for change, keys in gae_undo.items() if "critic_target" not in keys and "n_envs" not in keys},
        },
        "one_step_ac_tuned": {
            "no VecNormalize": {"normalize": False},
            "no advantage normalisation": {"normalize_advantage": False},
            "no gradient clipping": {"max_grad_norm": None},
            "actor learning rate 3e-4": {"learning_rate": 3e-4},
            "1 critic step an update": {"n_critic_updates": 1},
        },
        "one_step_ac_online_tuned": {
            "one env": {"n_envs": 1},
            "no VecNormalize": {"normalize": False},
            "no gradient clipping": {"max_grad_norm": None},
        },
        # Each key of the candidate (Tianshou's SAC) back to the report's value (sac_auto.yml)
        "sac_tuned": {
            "learning rate 3e-4": {"learning_rate": 3e-4},
            "1000 random steps, updates from step 500": {"start_steps": 1000, "learning_starts": 500},
            "batch 512": {"batch_size": 512},
            "50 gradient steps every 50 env steps": {"train_freq": 50, "gradient_steps": 50},
            "alpha tuned automatically": {"ent_coef": "auto"},
        },
    }[tuned]
    # Changes tried on top of the tuned entry and not adopted (the issues' lists)
    tried = {
        "sac_tuned": {
            # The report's fixed temperature, against Tianshou's 0.2
            "+ alpha 0.3": {"ent_coef": 0.3},
            # Two gradient steps an env step: twice the update's compute
            "+ 2 gradient steps an env step": {"gradient_steps": 2},
            # Layer-normalised critics (an option of SBX's policy only: run with --sac-backend sbx)
            "+ layer-normalised critics": {"policy_kwargs": "dict(net_arch=[256, 256], layer_norm=True)"},
            # PyTorch's initialisation of the networks, SB3's (an SBX engine's option; SB3's engine takes 'torch' only, what
            # it draws anyway): on the report's entry it gave +796 best weights over Flax's default, 5 seeds, p = 0.21
            # (docs/results/sbx_init.md). Adopted into sac_tuned.yml after 3 seeds (docs/results/tuning.md): on the
            # entry as it stands it changes nothing, and the committed screen folders (docs/results/ablation_sac_100k)
            # record the entry before it
            "+ PyTorch's initialisation (weight_init='torch')": {"weight_init": "torch"},
        },
    }.get(tuned, {
        "+ gamma^t factor on the policy step": {"discounted_policy_gradient": True},
        "+ no time-limit bootstrap": {"handle_timeout_termination": False},
        "+ state-independent std": {"policy_kwargs": "dict(state_dependent_std=False)"},
        "+ initial std exp(-0.5)": {"policy_kwargs": "dict(log_std_init=-0.5)"},
    })  # fmt: skip
    table: dict[str, Variant] = {"tuned": ("the tuned entry", tuned, {}), "report": ("the report's entry", algo, {})}
    for index, (change, overrides) in enumerate(undo.items()):
        table[f"undo{index}"] = (f"tuned, {change}", tuned, overrides)
    for index, (change, overrides) in enumerate(tried.items()):
        table[f"try{index}"] = (f"tuned {change}", tuned, overrides)
    return table


# Candidate fixes for the long runs of each tuned entry, one change each (issue 16's list): the curve falls after a
# good policy is found, so each one either shrinks the late updates or keeps the policy from collapsing its std
_LR_DECAY = {"learning_rate": "lin_1e-3", "critic_learning_rate": "lin_1e-3"}
# The GAE entry's best of the first 1M screen: 8 envs x 32 steps and the squashed mean
_GAE_BEST = {"n_steps": 32, "policy_kwargs": "dict(log_std_init=-0.5, squash_mean=True)"}
# The online actor-critic's fix10 (4 critic steps, rewards not scaled, squashed mean, both rates decayed to 0): the base
# of its later candidates
_ONLINE_FIX10 = {
    "n_critic_updates": 4, "normalize": "dict(norm_obs=True, norm_reward=False)", "policy_kwargs": "dict(squash_mean=True)",
    "learning_rate": "lin_3e-4", "critic_learning_rate": "lin_1e-3",
}  # fmt: skip
# The offline actor-critic's fix6 (the online fix10's recipe: rewards not scaled, squashed mean, rates decayed to 0):
# the base of its later candidates
_OFFLINE_FIX6 = {
    "normalize": "dict(norm_obs=True, norm_reward=False)", "policy_kwargs": "dict(squash_mean=True)", **_LR_DECAY,
}  # fmt: skip
STABILITY: dict[str, dict[str, dict[str, Any]]] = {
    "gae_reinforce_tuned": {
        "learning rates decayed linearly to 0 (lin_1e-3)": _LR_DECAY,
        "8 envs x 32 steps (256 transitions an update)": {"n_steps": 32},
        "std floor: log-std bounds (-2, 2)": {"policy_kwargs": "dict(log_std_init=-0.5, log_std_bounds=(-2.0, 2.0))"},
        "entropy bonus 0.01": {"ent_coef": 0.01},
        # The first screen's diagnostics (seed 0): 44% of the action means outside the bounds at 80k steps, 91% at 990k
        "action mean squashed into the bounds": {"policy_kwargs": "dict(log_std_init=-0.5, squash_mean=True)"},
        # The two that helped the final score in the first screen, together
        "8 envs x 32 steps and the squashed mean": _GAE_BEST,
        # The 1M screen's best (fix5) still falls from its peaks with small, steady updates (median KL ~1e-3): the
        # candidates that act late in training, on top of it
        "8 envs x 32 steps, squashed mean, learning rates decayed linearly to 0": {**_GAE_BEST, **_LR_DECAY},
        "8 envs x 32 steps, squashed mean, entropy bonus 0.01": {**_GAE_BEST, "ent_coef": 0.01},
        "8 envs x 32 steps, squashed mean, log-std bounds (-2, 2)": {
            **_GAE_BEST, "policy_kwargs": "dict(log_std_init=-0.5, squash_mean=True, log_std_bounds=(-2.0, 2.0))"},
        # The windowed n-step entry (same 8 x 32 rollout as fix1) keeps 3 of 5 seeds where fix1 keeps none; with
        # lambda = 1 the GAE entry's critic target is that entry's (the window's bootstrapped return), so lambda and
        # the initial std are what is left between them: lambda alone, on top of fix1 and of fix5
        "8 envs x 32 steps, lambda 1": {"n_steps": 32, "gae_lambda": 1.0},
        "8 envs x 32 steps, squashed mean, lambda 1": {**_GAE_BEST, "gae_lambda": 1.0},
        # lambda 1 alone (fix9) keeps no seed either: the initial std is the last difference; fix11 is the n-step
        # entry's settings exactly in the GAE class (a check that the classes agree), fix12 the std on top of fix5
        "8 envs x 32 steps, lambda 1, initial std 1": {
            "n_steps": 32, "gae_lambda": 1.0, "policy_kwargs": "dict(log_std_init=0.0)"},
        "8 envs x 32 steps, squashed mean, initial std 1": {
            "n_steps": 32, "policy_kwargs": "dict(log_std_init=0.0, squash_mean=True)"},
        # fix11 keeps 2 of 3 seeds (final 2270 ± 393, below the target's 2370): the late-training candidate on top
        # of it, learning rates decayed linearly to 0, so that the last updates are the smallest
        "8 envs x 32 steps, lambda 1, initial std 1, learning rates decayed linearly to 0": {
            "n_steps": 32, "gae_lambda": 1.0, "policy_kwargs": "dict(log_std_init=0.0)", **_LR_DECAY},
        # fix13 ends at 2438 ± 471 on 5 seeds, but with lambda 1 the GAE entry is the windowed n-step entry (the same
        # advantages and critic target): not an entry of REINFORCE with GAE. The same late decay with lambda 0.95
        # kept, on top of fix12 (squashed mean) and without it
        "8 envs x 32 steps, squashed mean, initial std 1, learning rates decayed linearly to 0": {
            "n_steps": 32, "policy_kwargs": "dict(log_std_init=0.0, squash_mean=True)", **_LR_DECAY},
        "8 envs x 32 steps, initial std 1, learning rates decayed linearly to 0": {
            "n_steps": 32, "policy_kwargs": "dict(log_std_init=0.0)", **_LR_DECAY},
    },
    "reinforce_tuned": {
        "learning rates decayed linearly to 0 (lin_1e-3)": _LR_DECAY,
        "8 complete episodes an update": {"n_episodes": 8},
        "action mean squashed into the bounds": {"policy_kwargs": "dict(squash_mean=True)"},
    },
    "one_step_ac_tuned": {
        "learning rates decayed linearly to 0 (lin_1e-3)": _LR_DECAY,
        "entropy bonus 0.01": {"ent_coef": 0.01},
        "action mean squashed into the bounds": {"policy_kwargs": "dict(squash_mean=True)"},
        # The squashed mean (fix2) is the one change that took a seed off standing (seed 1: 2568 at 900k steps), on a
        # curve that still swings: with the decay that kept the GAE entry's runs (its fix14)
        "action mean squashed into the bounds, learning rates decayed linearly to 0": {
            "policy_kwargs": "dict(squash_mean=True)", **_LR_DECAY},
        # fix3's decay freezes the policy before a seed leaves standing. What keeps standing still without it: the
        # TD errors of a standing episode shrink to a std of 1e-3-1e-2, and standardising them makes the actor
        # follow noise. The squashed mean with the TD errors as they are (an update as small as its errors)
        "action mean squashed into the bounds, advantages not standardised": {
            "policy_kwargs": "dict(squash_mean=True)", "normalize_advantage": False},
        # Issue 44: the online entry's best candidate (its fix10) hops on every seed with the rewards unscaled (a TD
        # target that does not move with VecNormalize's running std of the return), the squashed mean and both rates
        # decayed to 0; its 4 critic steps an update are already 10 here. That recipe on the offline entry, without and
        # with the decay
        "rewards not scaled: VecNormalize on observations only, action mean squashed": {
            "normalize": "dict(norm_obs=True, norm_reward=False)", "policy_kwargs": "dict(squash_mean=True)"},
        "rewards not scaled, action mean squashed, learning rates decayed linearly to 0": _OFFLINE_FIX6,
        # fix6 hops on every seed (best weights 2335-3150) and loses the hop on two of three while its rates decay
        # (seed 1: 2401 at 700k steps, 723 at the end): what is deployed, not the updates. The evaluations and the
        # saved model act with a moving average of the weights, over about the last 100 updates (one an episode);
        # the raw final is fix6's run of the same seed, whose training this leaves unchanged
        "fix6, a moving average of the weights acts (ema_decay 0.99)": {**_OFFLINE_FIX6, "ema_decay": 0.99},
    },
    "one_step_ac_online_tuned": {
        "learning rates decayed linearly to 0 (lin_3e-4, lin_1e-3)": {
            "learning_rate": "lin_3e-4", "critic_learning_rate": "lin_1e-3"},
        "std floor: log-std bounds (-2, 2)": {"policy_kwargs": "dict(log_std_bounds=(-2.0, 2.0))"},
        "action mean squashed into the bounds": {"policy_kwargs": "dict(squash_mean=True)"},
        # The tuned entry's diagnostics (1M, 3 seeds): the std grows, up to the default ceiling exp(2) in some
        # states, while the return falls; a ceiling of exp(0) = 1 instead
        "std ceiling 1: log-std bounds (-5, 0)": {"policy_kwargs": "dict(log_std_bounds=(-5.0, 0.0))"},
        # Neither the decay nor the std's bounds change the fall; the squashed mean (fix2) took one seed to a hop it
        # lost again. An online update follows 16 one-step TD errors: 64 envs give 4x the transitions an update
        # (still one step each, so still the one-step actor-critic), alone and with the squashed mean
        "64 envs (4x the transitions an update)": {"n_envs": 64},
        "action mean squashed into the bounds, 64 envs": {"policy_kwargs": "dict(squash_mean=True)", "n_envs": 64},
        # Nor does the batch. The one-step target is r + gamma V(s'), with r scaled by VecNormalize's running std of
        # the discounted return, a scale that moves as the policy does: the rewards unscaled (observations still
        # normalised), and a critic that tracks its target closer (4 steps an update instead of 1)
        "rewards not scaled: VecNormalize on observations only": {"normalize": "dict(norm_obs=True, norm_reward=False)"},
        "4 critic steps an update": {"n_critic_updates": 4},
        # Issue 44: what worked alone, together. fix7's closer critic is the one that finds hops, fix6's unscaled
        # rewards the best final (a target that does not move with the return's running std), the squashed mean
        # (fix2) the one that keeps the action means inside the bounds
        "4 critic steps, rewards not scaled, squashed mean": {
            "n_critic_updates": 4, "normalize": "dict(norm_obs=True, norm_reward=False)",
            "policy_kwargs": "dict(squash_mean=True)"},
        # The same, with the actor's learning rate decayed linearly to 0 by the budget: fix7 loses its hops by
        # 600-800k steps with updates of steady size, so that the last updates are the smallest (the critic's rate
        # is kept, so that it still tracks its targets)
        "4 critic steps, rewards not scaled, squashed mean, actor learning rate decayed to 0": {
            "n_critic_updates": 4, "normalize": "dict(norm_obs=True, norm_reward=False)",
            "policy_kwargs": "dict(squash_mean=True)", "learning_rate": "lin_3e-4"},
        # fix9 has the screen's best final (1136 ± 384) but keeps no seed: its seeds 0 and 1 still climb at 1M while
        # seed 2 falls from 1020 at 600k to 578. The critic's rate decayed too, so that its targets move less late
        "4 critic steps, rewards not scaled, squashed mean, both learning rates decayed to 0": _ONLINE_FIX10,
        # fix10 hops on every seed and keeps 1 of 5: its std stays wide (mean 0.5-0.9, 5-7 on some states late), so
        # that the deterministic policy evaluated is far from the sampled one trained. fix10 with the std's ceiling
        # at exp(0) = 1 (fix3's bounds)
        "fix10 and std ceiling 1: log-std bounds (-5, 0)": {
            **_ONLINE_FIX10, "policy_kwargs": "dict(squash_mean=True, log_std_bounds=(-5.0, 0.0))"},
        # fix10's evaluations swing between hops and falls from one to the next (seed 0: best 2840 ± 251 over seeds,
        # final 1638): what is deployed, not the updates. The evaluations and the saved model act with a moving
        # average of the weights, over about the last 1,000 updates (16,000 steps) or 10,000 (160,000 steps); the raw
        # final is fix10's run of the same seed, whose training this leaves unchanged (tests/test_update_options.py)
        "fix10, a moving average of the weights acts (ema_decay 0.999)": {**_ONLINE_FIX10, "ema_decay": 0.999},
        "fix10, a moving average of the weights acts (ema_decay 0.9999)": {**_ONLINE_FIX10, "ema_decay": 0.9999},
        # The critic's one-step target r + gamma V(s') moves with every update of the critic it trains (4 steps an
        # update, 62,500 updates in 1M steps): V(s') from a Polyak-averaged copy instead (DDPG's and SAC's target
        # network, tau 0.005: about the last 200 updates), the baseline V(s) still the critic's
        "fix10, a target critic bootstraps the TD target (tau 0.005)": {**_ONLINE_FIX10, "tau": 0.005},
        # fix10's std stays wide over most states (mean 0.5-0.9 all run long; fix11's ceiling at 1 did not narrow it),
        # so the deterministic policy evaluated is far from the sampled one trained. On the other tasks a smaller
        # initial std was the change the GAE entry's screens adopted (zoo_configs/gae_reinforce_tuned.yml): fix10
        # starting at exp(-1) = 0.37, and with SB3's state-independent std (one log-std vector, no state's outlier),
        # from 1 and from exp(-1)
        "fix10, initial std exp(-1) = 0.37": {**_ONLINE_FIX10, "policy_kwargs": "dict(squash_mean=True, log_std_init=-1.0)"},
        "fix10, state-independent std": {
            **_ONLINE_FIX10, "policy_kwargs": "dict(squash_mean=True, state_dependent_std=False)"},
        "fix10, state-independent std, initial std exp(-1) = 0.37": {
            **_ONLINE_FIX10, "policy_kwargs": "dict(squash_mean=True, state_dependent_std=False, log_std_init=-1.0)"},
        # fix10's deterministic policy swings by 1000-2000 between evaluations while the KL of an update is ~1e-5:
        # 62,500 updates add up. The actor's steps a third as large (lin_1e-4), the critic's kept
        "fix10, actor learning rate lin_1e-4": {**_ONLINE_FIX10, "learning_rate": "lin_1e-4"},
        # 64 envs alone (fix4) did not stop the entry's fall, but fix10 now finds a gait and loses it in swings of
        # the deterministic policy: 4x the one-step TD errors an update (64 envs, still one step each), a quarter of
        # the updates, each following a less noisy gradient
        "fix10, 64 envs (4x the transitions an update)": {**_ONLINE_FIX10, "n_envs": 64},
    },
}  # fmt: skip


# Candidate changes of a tuned entry on another task than Hopper (issue 27), one change each on top of the task's
# entry, which starts as Hopper's (zoo_configs/<tuned>.yml). The order names the folders (fixN): append only.
TASK: dict[str, dict[str, dict[str, Any]]] = {
    "gae_reinforce_tuned": {
        # HalfCheetah with Hopper's entry (seed 0): the deterministic policy's score swings by hundreds between
        # evaluations while the std stays near 0.7-0.8 and the action means sit near the bounds; rl_zoo3's PPO
        # starts these tasks at std exp(-2). A smaller initial std, the mean still squashed
        "initial std exp(-1) = 0.37": {"policy_kwargs": "dict(log_std_init=-1.0, squash_mean=True)"},
        # Its updates are small (KL ~1e-4 an update, ~3900 updates in 1M steps, where SB3's A2C with rl_zoo3's
        # MuJoCo entry makes 200,000): four times the updates (8 envs x 8 steps, 64 transitions each), or three
        # times the step size
        "8 envs x 8 steps (4x the updates)": {"n_steps": 8},
        "learning rates lin_3e-3": {"learning_rate": "lin_3e-3", "critic_learning_rate": "lin_3e-3"},
        # Walker2d with Hopper's entry (seed 0): best 2732 at 400k steps, final 733; the std stays near 0.9 and the
        # action means near the bounds (|mean| ~0.9) to the end, so the deterministic policy that is evaluated is
        # far from the sampled one that is trained. rl_zoo3's PPO starts at exp(-2)
        "initial std exp(-2) = 0.14": {"policy_kwargs": "dict(log_std_init=-2.0, squash_mean=True)"},
        # Initial std exp(-1) (fix0) is the best of the three on both tasks, but Walker2d still falls from its peaks
        # (2837 at 550k steps, final 1381), and its state-dependent std reaches 2-4.7 in some states late in the run
        # while its median stays 0.34: the std one parameter vector, as SB3's A2C/PPO have it
        "initial std exp(-1), state-independent": {
            "policy_kwargs": "dict(log_std_init=-1.0, squash_mean=True, state_dependent_std=False)"
        },
    },
    "reinforce_tuned": {
        "initial std exp(-1) = 0.37": {"policy_kwargs": "dict(log_std_init=-1.0)"},
        "learning rates decayed linearly to 0 (lin_1e-3)": _LR_DECAY,
        "action mean squashed into the bounds": {"policy_kwargs": "dict(squash_mean=True)"},
    },
}


# Candidate changes on top of the task's own entry (zoo_configs/<tuned>.yml for --env): for issue 48 (the model a run
# ends with at PPO's level), screened on Walker2d-v4 first, where the fall is the largest, and for issue 47 (SAC at
# 100k steps). The order names the folders (fixN): append only.
KEEP: dict[str, dict[str, dict[str, Any]]] = {
    "gae_reinforce_tuned": {
        # Walker2d's median KL an update is 0.00038 and the curve swings by a thousand between evaluations: each
        # update follows a noisy gradient of 256 transitions. Twice the transitions an update, by a longer rollout
        # (the same 8 envs, 64 steps: fewer cuts bootstrapped by V) or by more envs (16 x 32: the same cut length)
        "8 envs x 64 steps (512 transitions an update)": {"n_steps": 64},
        "16 envs x 32 steps (512 transitions an update)": {"n_envs": 16},
        # The KL of an update is 9e-4 early (median over the first 100k steps of benchmark_1m/diagnostics, seed 0),
        # 7.5e-5 late, as the learning rate decays: the actor's rate adapted to each update's KL (rsl_rl's schedule,
        # desired_kl), the early size held all run (the factor undoes the decay, within its bounds 0.01-100)
        "learning rate adapted to a KL of 1e-3 an update (desired_kl)": {"desired_kl": 0.001},
        # What is deployed, not the updates: the evaluations and the saved model act with a moving average of the
        # weights (0.99 an update: about the last 100 updates, 25,600 steps); the raw final is the task's entry's
        # run of the same seed, whose training this leaves unchanged (tests/test_update_options.py)
        "moving average of the weights acts (ema_decay 0.99)": {"ema_decay": 0.99},
        # The anchor it is measured against, rl_zoo3's PPO for Walker2d-v4 (zoo_configs/ppo_zoo.yml), acts and
        # judges with 256 x 256 ReLU networks, where the entry has SB3's default 64 x 64 tanh: the capacity, alone,
        # the rest of the entry kept (its initial std exp(-1), squashed mean)
        "256 x 256 ReLU networks (rl_zoo3 PPO's for Walker2d)": {
            "policy_kwargs": "dict(log_std_init=-1.0, squash_mean=True, net_arch=dict(pi=[256, 256], vf=[256, 256]), "
            "activation_fn=nn.ReLU)"},
        # A larger critic only (256 x 256, tanh as the actor's): a value function that fits the returns closer, the
        # actor SB3's default 64 x 64
        "256 x 256 critic, 64 x 64 actor": {
            "policy_kwargs": "dict(log_std_init=-1.0, squash_mean=True, net_arch=dict(pi=[64, 64], vf=[256, 256]))"},
        # fix1 keeps every seed (5/5) on curves that climb and do not fall back, but two seeds start late (seed 2 reads 891
        # at 600k steps and 2639 at 700k, seed 4 sits near 1500 from 600k): twice the transitions an update give a gradient of
        # half the variance, so a step twice as large (the actor's and the critic's rates lin_2e-3)
        "16 envs x 32 steps, learning rates lin_2e-3": {
            "n_envs": 16, "learning_rate": "lin_2e-3", "critic_learning_rate": "lin_2e-3"},
        # fix6's larger step lost what fix1 kept (finals 1525 and 1737): the noise of the gradient, not the size of
        # its step, is what fix1 changed. Four times the entry's transitions an update (32 envs x 32 steps), the
        # rates as the entry's
        "32 envs x 32 steps (1024 transitions an update)": {"n_envs": 32},
    },
    # Issue 48's REINFORCE half (reinforce_tuned keeps 4 of 5 seeds on every task): Walker2d keeps 3 of 5
    # (benchmark_1m). Each update follows the gradient of 4 complete episodes at a constant rate 1e-3: twice the
    # episodes an update (GAE's fix1 kept 5 of 5 on Walker2d with twice the transitions), and with the rates decayed
    # linearly to 0 as well (the decay of the GAE entry). Both stay Monte-Carlo returns of complete episodes
    "reinforce_tuned": {
        "8 complete episodes an update": {"n_episodes": 8},
        "8 complete episodes an update, learning rates decayed linearly to 0 (lin_1e-3)": {"n_episodes": 8, **_LR_DECAY},
        # The entry's Walker2d runs (tuned, seeds 0-1): the KL of an update ten times the GAE entry's (median 2.7-3.1e-3,
        # at the constant 1e-3) and 0.30-0.56 of the action means out of bounds late. The GAE entry's two keys that
        # answer these, the squashed mean and the rates decayed linearly to 0, on the entry's 4 episodes an update
        "action mean squashed into the bounds, learning rates decayed linearly to 0 (lin_1e-3)": {
            "policy_kwargs": "dict(log_std_init=-1.0, squash_mean=True)", **_LR_DECAY},
    },
    # Issue 47 (SAC at the front at 100k steps): on SBX (--sac-backend sbx), Walker2d-v4 and Ant-v4 first, 2 seeds a
    # variant; the task's entry is Hopper's on every task (zoo_configs/sac_tuned.yml)
    "sac_tuned": {
        # A one-seed probe on Hopper ended its last 3 evaluations at 2741 with auto alpha, 855 with the fixed 0.2
        "alpha tuned automatically (target entropy -dim(A))": {"ent_coef": "auto"},
        # Critics that keep their scale as the return grows (SBX's layer_norm), alone and with DroQ's dropout 0.01
        # (Hiraoka et al., 2022): Ant falls below standing still once updates start, a sign of critic overestimation
        "layer-normalised critics": {"policy_kwargs": "dict(net_arch=[256, 256], layer_norm=True)"},
        "layer-normalised critics with dropout 0.01 (DroQ's critic)": {
            "policy_kwargs": "dict(net_arch=[256, 256], layer_norm=True, dropout_rate=0.01)"},
        # 3-step returns: the reward of three steps before the bootstrap (SBX's n_steps), a target that propagates
        # faster in a short budget
        "3-step returns": {"n_steps": 3},
        # Fewer random steps first: 5,000 instead of 10,000, 5% of the budget
        "5000 random steps, updates from step 5000": {"start_steps": 5000, "learning_starts": 5000},
        "auto alpha and layer-normalised critics": {
            "ent_coef": "auto", "policy_kwargs": "dict(net_arch=[256, 256], layer_norm=True)"},
        # auto alpha (fix0) and 3-step returns (fix3) each raised Walker2d's AUC on seed 0 (545 and 825 against the
        # entry's 429): the two together
        "auto alpha and 3-step returns": {"ent_coef": "auto", "n_steps": 3},
    },
}  # fmt: skip


def stability_variants(
    tuned: str, screen: dict[str, dict[str, dict[str, Any]]] = STABILITY, base: str = "the tuned entry"
) -> dict[str, Variant]:
    """The ``tuned`` entry as it is (described as ``base``), and each candidate fix of ``screen`` (default
    :data:`STABILITY`) on top of it alone."""
    table: dict[str, Variant] = {"tuned": (base, tuned, {})}
    for index, (change, overrides) in enumerate(screen.get(tuned, {}).items()):
        table[f"fix{index}"] = (f"{'tuned' if base == 'the tuned entry' else base} + {change}", tuned, overrides)
    return table


def summary(runs: list[dict[str, Any]]) -> dict[str, float]:
    """Seeds, and mean and std over them of the performance, the final policy's score and the normalized AUC, and
    how many seeds kept what they learned (final >= 0.8 x performance)."""
    performance = [run["performance"] for run in runs]
    final = [run["final"] for run in runs]
    normalized = [run["auc_normalized"] for run in runs]
    return {
        "seeds": len(runs),
        "performance": float(np.mean(performance)),
        "performance_std": float(np.std(performance)),
        "final": float(np.mean(final)),
        "final_std": float(np.std(final)),
        "kept": sum(run["kept"] for run in runs),
        "auc_normalized": float(np.mean(normalized)),
        "auc_normalized_std": float(np.std(normalized)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("tuned", choices=registry.TUNED_NAMES, help="the tuned entry")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--timesteps", type=int, default=100_000)
    parser.add_argument("--eval-freq", type=int, default=5000)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--final-episodes", type=int, default=20)
    parser.add_argument("--eval-envs", type=int, default=EVAL_ENVS, help="evaluation envs at once (1: as before them)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", nargs="+", default=None, help="run these variants only (default: all)")
    parser.add_argument(
        "--screen",
        choices=("ablation", "stability", "task", "keep"),
        default="ablation",
        help="the leave-one-out ablation, the candidate fixes for long runs, the candidate changes for another "
        "task than Hopper, or the candidate changes that keep what a run learns on the task's own entry (issue 48) "
        "(default: ablation)",
    )
    parser.add_argument("--env", default="Hopper-v4", help="the task (default: Hopper-v4)")
    parser.add_argument("--diagnostics-freq", type=int, default=0, help="measure an update every N steps (0: none)")
    parser.add_argument("--sac-backend", choices=("sb3", "sbx"), default="sb3", help="the engine of a SAC entry")
    args = parser.parse_args(argv)

    if args.screen == "ablation":
        table = variants(args.tuned)
    elif args.screen == "stability":
        table = stability_variants(args.tuned)
    elif args.screen == "task":  # the task's entry (the folder name "tuned") starts as Hopper's
        table = stability_variants(args.tuned, TASK, base="the task's entry (Hopper's)")
    else:
        table = stability_variants(args.tuned, KEEP, base="the task's entry")
    chosen = {name: table[name] for name in (args.only or table)}
    base = Protocol(
        env_id=args.env,
        timesteps=args.timesteps,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        final_episodes=args.final_episodes,
        seeds=tuple(args.seeds),
        eval_envs=args.eval_envs,
        diagnostics_freq=args.diagnostics_freq,
        sac_backend=args.sac_backend,
    )
    protocols = {name: replace(base, rows=(row,), extra=overrides) for name, (_, row, overrides) in chosen.items()}
    # Each variant's folder gets its protocol.json; only its missing runs are run
    jobs = [
        (row, seed, protocol, args.out / name)
        for name, protocol in protocols.items()
        for row, seed in start(protocol, args.out / name)[0]
    ]
    for result in run_jobs(jobs, args.workers):
        status = (
            result["error"] if "error" in result else f"{result['performance']:.0f}, AUC-norm {result['auc_normalized']:.0f}"
        )
        print(f"{result['row']} seed {result['seed']}: {status}", flush=True)

    rows = []
    seeds: set[int] = set()  # of every run in the table, which may be more than this call's (a resumed screen)
    for name in table:
        folder = args.out / name
        runs = load_runs(folder) if (folder / "runs").is_dir() else []
        if not runs:
            continue
        seeds.update(run["seed"] for run in runs)
        write_table(folder)
        write_plot(folder)
        write_diagnostics_plots(folder)
        rows.append({"variant": name, "change": table[name][0], "overrides": json.dumps(table[name][2]), **summary(runs)})
    tuned = next((row for row in rows if row["variant"] == "tuned"), None)
    with open(args.out / "ablation.csv", "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    title = {
        "ablation": "Ablation",
        "stability": "Stability screen (candidate fixes for long runs)",
        "task": "Task screen (candidate changes for another task)",
        "keep": "Keep screen (candidate changes that keep what a run learns)",
    }[args.screen]
    lines = [
        f"# {title} of {args.tuned} on {base.env_id}",
        "",
        f"{args.timesteps} steps a run, seeds {' '.join(map(str, sorted(seeds)))} (each variant's count in its row); "
        f"evaluation of {args.eval_episodes} "
        f"deterministic episodes every {args.eval_freq} steps and at the start; performance = the best weights over "
        f"{args.final_episodes} episodes; final = the mean of the last {FINAL_EVALUATIONS} evaluations, kept = the "
        f"seeds whose final is at least {KEPT} x their performance. Mean ± std over seeds; the difference is from the "
        "tuned entry.",
        "",
        "| variant | change | seeds | performance | final | kept | AUC normalized | AUC normalized - tuned |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        delta = f"{row['auc_normalized'] - tuned['auc_normalized']:+.0f}" if tuned and row is not tuned else ""
        lines.append(
            f"| {row['variant']} | {row['change']} `{row['overrides']}` | {row['seeds']} | "
            f"{row['performance']:.0f} ± {row['performance_std']:.0f} | {row['final']:.0f} ± {row['final_std']:.0f} | "
            f"{row['kept']}/{row['seeds']} | {row['auc_normalized']:.0f} ± {row['auc_normalized_std']:.0f} | {delta} |"
        )
    (args.out / "ablation.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
