"""PPO update speed: this toolkit's ``ppo_update`` against rsl-rl-lib's ``PPO.update``, same rollouts.

Both update the PPO imitator's actor-critic size (PHC's 934-d observation, 69
actions, hidden 512-256) on one rollout of ``envs`` x ``steps`` samples: GAE,
``epochs`` passes of ``minibatch``-sized batches (rsl-rl: ``num_mini_batches``
= samples / minibatch), clipped surrogate, value loss, gradient clipping, Adam,
the observation normaliser updated once per rollout (ours :class:`RunningNorm`,
rsl-rl's ``EmpiricalNormalization`` in actor and critic). Timed: closing the
rollout (advantages, returns) plus the update, the median of ``--repeats``
runs interleaved (ours, rsl-rl, ours, ...) on one thread. rsl-rl-lib is
optional (``pip install rsl-rl-lib``); without it only our figure is printed.

    python benchmarks/bench_ppo_update.py [--repeats 5] [--threads 1]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from simxr_bench.teachers.ppo.algorithm import Rollout, ppo_update
from simxr_bench.teachers.ppo.policy import ActorCritic, PolicyConfig
from simxr_bench.teachers.ppo.trainer import PPOConfig

SIZES = ((16, 32), (64, 32), (256, 32))  # (envs, steps per env): the default PPO run's, then larger ones


def _rollout(envs: int, steps: int, obs_dim: int, act_dim: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "obs": rng.normal(size=(steps, envs, obs_dim)).astype(np.float32),
        "act": rng.normal(scale=0.2, size=(steps, envs, act_dim)).astype(np.float32),
        "rew": rng.random((steps, envs)).astype(np.float32),
        "done": rng.random((steps, envs)) < 0.02,
    }


def time_ours(data: dict, cfg: PPOConfig, policy: PolicyConfig) -> float:
    torch.manual_seed(0)
    model = ActorCritic(policy)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    with torch.no_grad():
        obs = torch.as_tensor(data["obs"])
        dist = model.distribution(obs)
        logp = dist.log_prob(torch.as_tensor(data["act"])).sum(-1).numpy()
        val = model.value(obs).numpy()
        last = model.value(obs[-1]).numpy()
    rollout = Rollout()
    for t in range(data["obs"].shape[0]):
        rollout.add(data["obs"][t], data["act"][t], logp[t], val[t], data["rew"][t], data["done"][t])
    start = time.perf_counter()
    ppo_update(model, opt, rollout.finish(last, cfg.gamma, cfg.lam), cfg, cfg.seed)
    return time.perf_counter() - start


def time_rsl(data: dict, cfg: PPOConfig, policy: PolicyConfig) -> float:
    from rsl_rl.algorithms import PPO
    from rsl_rl.models import MLPModel
    from rsl_rl.storage import RolloutStorage
    from tensordict import TensorDict

    torch.manual_seed(0)
    steps, envs = data["obs"].shape[:2]
    first = TensorDict({"policy": torch.as_tensor(data["obs"][0])}, batch_size=[envs])
    groups = {"actor": ["policy"], "critic": ["policy"]}
    dist = {"class_name": "GaussianDistribution", "init_std": float(np.exp(policy.init_log_std))}
    common = {"hidden_dims": policy.hidden, "activation": "swish", "obs_normalization": True}
    actor = MLPModel(first, groups, "actor", policy.act_dim, distribution_cfg=dist, **common)
    critic = MLPModel(first, groups, "critic", 1, **common)
    storage = RolloutStorage("rl", envs, steps, first, (policy.act_dim,))
    ppo = PPO(
        actor,
        critic,
        storage,
        num_learning_epochs=cfg.epochs,
        num_mini_batches=max(1, steps * envs // cfg.minibatch),
        clip_param=cfg.clip,
        gamma=cfg.gamma,
        lam=cfg.lam,
        value_loss_coef=cfg.value_coef,
        entropy_coef=cfg.entropy_coef,
        learning_rate=cfg.lr,
        max_grad_norm=cfg.max_grad_norm,
        use_clipped_value_loss=False,
        schedule="fixed",
    )
    for t in range(steps):  # the same samples stored as its runner stores them
        obs = TensorDict({"policy": torch.as_tensor(data["obs"][t])}, batch_size=[envs])
        with torch.inference_mode():
            ppo.act(obs)
        ppo.transition.actions = torch.as_tensor(data["act"][t])
        ppo.process_env_step(obs, torch.as_tensor(data["rew"][t]), torch.as_tensor(data["done"][t]).to(torch.long), {})
    last = TensorDict({"policy": torch.as_tensor(data["obs"][-1])}, batch_size=[envs])
    start = time.perf_counter()
    with torch.inference_mode():
        ppo.compute_returns(last)
    ppo.update()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    try:
        import rsl_rl  # noqa: F401

        have_rsl = True
    except ImportError as exc:
        print(f"rsl-rl-lib not importable ({exc}): only this toolkit's update is timed")
        have_rsl = False
    cfg, policy = PPOConfig(), PolicyConfig()
    print(f"threads {args.threads}, epochs {cfg.epochs}, minibatch {cfg.minibatch}, median of {args.repeats}")
    for envs, steps in SIZES:
        data = _rollout(envs, steps, policy.obs_dim, policy.act_dim, seed=envs)
        ours, rsl = [], []
        for _ in range(args.repeats):
            ours.append(time_ours(data, cfg, policy))
            if have_rsl:
                rsl.append(time_rsl(data, cfg, policy))
        a = statistics.median(ours)
        line = f"{envs:4d} envs x {steps} steps: ours {1000 * a:8.1f} ms"
        if rsl:
            b = statistics.median(rsl)
            line += f"   rsl-rl {1000 * b:8.1f} ms   rsl-rl / ours {b / a:.2f}"
        print(line)


if __name__ == "__main__":
    main()
