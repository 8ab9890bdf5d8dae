"""Learning benchmark: update rate, env-steps/s with learning, decision latency.

Run: ``.venv/bin/python bench/learning.py`` (1-2 minutes on 2 cores; every measurement is a time
window, so a slow or loaded CPU does not stretch the run past ~3 minutes). All figures come from
one run on one machine; rates are medians over interleaved rounds so that background load hits both
sides of each comparison alike. The last line printed is one JSON object, with the CPU model.

1. SAC-discrete updates/s, 4×256 MLPs, batch 256: ``sas_ros.rl.SacDiscrete`` against a plain PyTorch
   implementation written the obvious way (one ``nn.Sequential`` per critic and target, autograd,
   ``torch.optim.Adam`` defaults, a second no-grad critic pass for the actor loss, Polyak by loop).
   Also both in bfloat16: ``SacConfig(matmul_dtype="bfloat16")`` against the plain one under
   ``torch.autocast(dtype=bfloat16)`` (AMX on Sapphire Rapids). Only on a CPU with native bfloat16
   (``amx_bf16`` or ``avx512_bf16``): elsewhere torch emulates it ~10-40x slower, the bfloat16 keys
   are null and ``"bf16"`` says why. Where the default runs its float32 matmuls in oneDNN's kernels
   (``matmul_backend``: a non-Intel CPU with AVX-512), the same agent with torch's own (MKL) beside it.
2. Headless env-steps/s including learning on sparse PointMaze-Medium: SaS (skills of 8–16 steps,
   one update per skill) against SB3 SAC (one update per primitive step), same network size.
3. Policy decision latency at batch 1 (``SkillPolicy.act``, deterministic), p50/p99.
4. Headless SaS env-steps/s including learning on sparse AntMaze-UMaze at the paper's update ratio (one
   update per decision, batch 256, replay 1M): the pipelined loop (``sas_ros.rl.pipeline``, simulator and
   learner on the two cores) with 2 × 256 and 4 × 256, in float32 and, where native, bfloat16 matmuls
   (``sas_antmaze_fastest_loop`` and ``sas_antmaze_fastest_speedup`` name the fastest), against the serial
   trainer (``--loop serial``) with the authors' 4 × 256 (``sas_antmaze_env_steps_per_s`` is the first,
   ``sas_antmaze_speedup`` its ratio to the serial one). Beside them, the same skill env alone with random
   skills and no learning (``sas_antmaze_sim_only_env_steps_per_s``): the rate no loop with one simulator
   can pass, and its ratio to the serial trainer (``sas_antmaze_speedup_ceiling``); and MuJoCo alone, ``mj_step``
   with no env around it (``sas_antmaze_physics_only_env_steps_per_s``, ``sas_antmaze_speedup_physics_ceiling``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812

from host import cpu_model, machine, print_result  # bench/host.py, next to this file

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sas_ros.rl.replay import Batch
from sas_ros.rl import ReplayBuffer, SacConfig, SacDiscrete, SkillEnv, SkillPolicy, smdp_return
from sas_ros.rl.baselines import make_flat_env, make_sb3_sac
from sas_ros.rl.sac_discrete import NATIVE_BF16_CPU_FLAGS, bfloat16_emulated, onednn_matmuls
from sas_ros.sim.mazes import MazeTask, flatten_observation, make_env, reset_options
from sas_ros.skills import Vocabulary

OBS_DIM = 8
N_SKILLS = 64
UPDATE_KEYS = ("updates_per_s", "plain_updates_per_s", "bf16_updates_per_s", "plain_bf16_updates_per_s",
               "torch_matmul_updates_per_s", "updates_per_s_max", "plain_updates_per_s_max", "bf16_updates_per_s_max",
               "plain_bf16_updates_per_s_max", "torch_matmul_updates_per_s_max", "speedup", "speedup_bf16",
               "bf16_over_plain_fp32", "onednn_over_torch_matmul")


def bf16_skip_reason(cpuinfo: str | None = None) -> str | None:
    """Why the bfloat16 rows are skipped on this CPU (``cpuinfo``: /proc/cpuinfo's text, read when
    None), or None where it has native bfloat16."""
    if bfloat16_emulated("cpu", cpuinfo):
        return f"skipped: emulated on this CPU (no {'/'.join(NATIVE_BF16_CPU_FLAGS)})"
    return None


# ------------------------------------------------------------------ the plain reference implementation
def _mlp(inp: int, hidden: tuple[int, ...], out: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(inp, h), nn.ReLU()]
        inp = h
    layers.append(nn.Linear(inp, out))
    return nn.Sequential(*layers)


class PlainSacDiscrete:
    """SAC-discrete the obvious way: separate modules, autograd everywhere."""

    def __init__(self, obs_dim: int, n_actions: int, cfg: SacConfig, *, autocast_bf16: bool = False) -> None:
        self.cfg = cfg
        self.autocast_bf16 = autocast_bf16
        """Run the update under ``torch.autocast`` with bfloat16 (the obvious way to use AMX)."""
        self.actor = _mlp(obs_dim, cfg.hidden, n_actions)
        self.qf1, self.qf2 = _mlp(obs_dim, cfg.hidden, n_actions), _mlp(obs_dim, cfg.hidden, n_actions)
        self.qf1_t, self.qf2_t = _mlp(obs_dim, cfg.hidden, n_actions), _mlp(obs_dim, cfg.hidden, n_actions)
        self.qf1_t.load_state_dict(self.qf1.state_dict())
        self.qf2_t.load_state_dict(self.qf2.state_dict())
        self.q_opt = torch.optim.Adam(list(self.qf1.parameters()) + list(self.qf2.parameters()), lr=cfg.lr)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr)
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=cfg.lr)
        self.target_entropy = cfg.target_entropy_scale * np.log(n_actions)

    def _policy(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        logits = self.actor(obs)
        return F.log_softmax(logits, -1), F.softmax(logits, -1)

    def update(self, obs: torch.Tensor, act: torch.Tensor, rew: torch.Tensor, disc: torch.Tensor,
               nobs: torch.Tensor) -> float:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.autocast_bf16):
            return self._update(obs, act, rew, disc, nobs)

    def _update(self, obs: torch.Tensor, act: torch.Tensor, rew: torch.Tensor, disc: torch.Tensor,
                nobs: torch.Tensor) -> float:
        alpha = self.log_alpha.exp().item()
        with torch.no_grad():
            nlogp, nprobs = self._policy(nobs)
            qn = torch.min(self.qf1_t(nobs), self.qf2_t(nobs))
            y = rew + disc * (nprobs * (qn - alpha * nlogp)).sum(1)
        q1 = self.qf1(obs).gather(1, act[:, None]).squeeze(1)
        q2 = self.qf2(obs).gather(1, act[:, None]).squeeze(1)
        q_loss = F.mse_loss(q1, y) + F.mse_loss(q2, y)
        self.q_opt.zero_grad()
        q_loss.backward()
        self.q_opt.step()
        logp, probs = self._policy(obs)
        with torch.no_grad():
            q = torch.min(self.qf1(obs), self.qf2(obs))
        actor_loss = (probs * (alpha * logp - q)).sum(1).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        alpha_loss = (probs.detach() * (-self.log_alpha.exp() * (logp + self.target_entropy).detach())).sum(1).mean()
        self.alpha_opt.zero_grad()
        alpha_loss.backward()
        self.alpha_opt.step()
        with torch.no_grad():
            for net, tgt in ((self.qf1, self.qf1_t), (self.qf2, self.qf2_t)):
                for p, tp in zip(net.parameters(), tgt.parameters()):
                    tp.data.copy_(self.cfg.tau * p.data + (1 - self.cfg.tau) * tp.data)
        return q_loss.item()


# ------------------------------------------------------------------ 1. updates/s
def bench_updates(timed_s: float, window_s: float, *, bf16: bool) -> dict[str, float | None]:
    """float32 (the headline) and, with ``bf16``, bfloat16 matmuls, each against the plain implementation
    in the same precision: each variant updates for ``window_s`` per round, over as many rounds (at least 3)
    as fill ``timed_s`` in all, so that the bfloat16 rows do not lengthen the run."""
    cfg = SacConfig()
    rng = np.random.default_rng(0)
    buf = ReplayBuffer(OBS_DIM, 100_000, seed=0)
    for _ in range(20_000):
        buf.add(rng.normal(size=OBS_DIM), int(rng.integers(N_SKILLS)), float(rng.random() < 0.01),  # noqa: PLR2004
                0.99 ** int(rng.integers(1, 16)), rng.normal(size=OBS_DIM))
    ours = SacDiscrete(OBS_DIM, N_SKILLS, cfg, seed=0)
    variants: dict[str, Callable[[Batch], object]] = {
        "updates_per_s": ours.update,
        "plain_updates_per_s": _unpacked(PlainSacDiscrete(OBS_DIM, N_SKILLS, cfg).update),
    }
    if ours.onednn:  # the default picked oneDNN's kernels here: torch's own beside them
        torch_matmuls = dataclasses.replace(cfg, matmul_backend="torch")
        variants["torch_matmul_updates_per_s"] = SacDiscrete(OBS_DIM, N_SKILLS, torch_matmuls, seed=0).update
    if bf16:
        variants |= {
            "bf16_updates_per_s": SacDiscrete(OBS_DIM, N_SKILLS, dataclasses.replace(cfg, matmul_dtype="bfloat16"),
                                              seed=0).update,
            "plain_bf16_updates_per_s": _unpacked(PlainSacDiscrete(OBS_DIM, N_SKILLS, cfg, autocast_bf16=True).update),
        }
    torch.manual_seed(0)
    batches = [buf.sample(cfg.batch_size) for _ in range(64)]
    for update in variants.values():  # warm-up: 10 updates or one window, so a slow CPU is not held up here
        t = time.perf_counter()
        for b in batches[:10]:
            update(b)
            if time.perf_counter() - t >= window_s:
                break
    rates: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(max(3, round(timed_s / (window_s * len(variants))))):  # interleaved, so background load hits every variant alike
        for name, update in variants.items():
            n, t = 0, time.perf_counter()
            while (elapsed := time.perf_counter() - t) < window_s:
                update(batches[n % len(batches)])
                n += 1
            rates[name].append(n / elapsed)
    out = {name: statistics.median(r) for name, r in rates.items()}
    out |= {f"{name.removesuffix('_per_s')}_per_s_max": max(r) for name, r in rates.items()}
    out["speedup"] = out["updates_per_s"] / out["plain_updates_per_s"]
    if ours.onednn:
        out["onednn_over_torch_matmul"] = out["updates_per_s"] / out["torch_matmul_updates_per_s"]
    if bf16:
        out["speedup_bf16"] = out["bf16_updates_per_s"] / out["plain_bf16_updates_per_s"]
        out["bf16_over_plain_fp32"] = out["bf16_updates_per_s"] / out["plain_updates_per_s"]
    return {key: out.get(key) for key in UPDATE_KEYS}  # the bfloat16 keys stay, null, where skipped


def _unpacked(update: Callable[..., object]) -> Callable[[Batch], object]:
    return lambda batch: update(*batch)


# ------------------------------------------------------------------ 2. env-steps/s with learning
def _bench_skills(rng: np.random.Generator) -> list[np.ndarray]:
    directions = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)])
    return [np.repeat(directions[rng.integers(8, size=2)], rng.integers(4, 9), axis=0) for _ in range(N_SKILLS)]


def bench_sas_env_steps(window_s: float, learning_starts: int) -> dict[str, float]:
    """SaS's env-steps/s over ``window_s`` of learning (the random-skill fill before it is not timed)."""
    task = MazeTask()  # sparse PointMaze-Medium
    cfg = SacConfig(learning_starts=learning_starts, buffer_size=100_000)
    env = SkillEnv(make_env(task), _bench_skills(np.random.default_rng(0)), obs_fn=flatten_observation)
    agent = SacDiscrete(OBS_DIM, N_SKILLS, cfg, seed=0)
    buf = ReplayBuffer(OBS_DIM, cfg.buffer_size, seed=0)
    opts = reset_options(task)
    obs, _ = env.reset(seed=0, options=opts)
    done_steps, t0, timed_from = 0, 0.0, None
    rng = np.random.default_rng(1)
    while timed_from is None or time.perf_counter() - t0 < window_s:
        if len(buf) >= learning_starts and timed_from is None:
            timed_from, t0 = done_steps, time.perf_counter()  # time the learning phase only
        skill = int(rng.integers(N_SKILLS)) if len(buf) < learning_starts else int(agent.predict(obs))
        nobs, _, term, trunc, info = env.step(skill)
        r, d = smdp_return(info["rewards"], cfg.gamma, term)
        buf.add(obs, skill, r, d, nobs)
        done_steps += info["primitive_steps"]
        if len(buf) >= learning_starts:
            agent.update(buf.sample(cfg.batch_size))
        obs = env.reset(options=opts)[0] if term or trunc else nobs
    elapsed = time.perf_counter() - t0
    env.close()
    return {"sas_env_steps_per_s": (done_steps - timed_from) / elapsed, "sas_updates": float(agent.num_updates),
            "sas_mean_skill_length": float(np.mean([len(s) for s in env.skills]))}


def bench_sb3_env_steps(window_s: float, learning_starts: int) -> dict[str, float]:
    """SB3 SAC's env-steps/s over ``window_s`` of learning (one update per env step)."""
    from stable_baselines3.common.callbacks import BaseCallback  # noqa: PLC0415

    class StopAfter(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.start = time.perf_counter()

        def _on_step(self) -> bool:
            return time.perf_counter() - self.start < window_s

    task = MazeTask()
    cfg = SacConfig(learning_starts=learning_starts, buffer_size=100_000)
    model = make_sb3_sac(make_flat_env(task), cfg, seed=0)
    model.learn(total_timesteps=learning_starts + 10)  # fill and warm up, not timed
    before, t = model.num_timesteps, time.perf_counter()
    # total_timesteps only caps the window: the callback ends it
    model.learn(total_timesteps=10_000_000, reset_num_timesteps=False, callback=StopAfter())
    return {"sb3_sac_env_steps_per_s": (model.num_timesteps - before) / (time.perf_counter() - t)}


# ------------------------------------------------------------------ 4. AntMaze: the pipelined loop against the serial one
ANTMAZE_LOOPS = (("serial", (256, 256, 256, 256), "float32"), ("pipeline", (256, 256), "float32"),
                 ("pipeline", (256, 256, 256, 256), "float32"), ("pipeline", (256, 256), "bfloat16"),
                 ("pipeline", (256, 256, 256, 256), "bfloat16"))
"""The current trainer as ``train --loop serial`` runs it (the authors' 4 x 256), the pipelined loop with the
agent of the 1M-steps-in-20-minutes target and with the authors' agent, and both in bfloat16 matmuls where
the CPU has them natively (elsewhere those rows' keys are null)."""


def antmaze_skills() -> tuple[MazeTask, Vocabulary]:
    """Sparse AntMaze-UMaze and SaS-freq skills of mean length ~10 from the bundled bag."""
    from sas_ros.data.reader import load_demonstrations  # noqa: PLC0415
    from sas_ros.experiments.inputs import vocabulary_of_mean_length  # noqa: PLC0415
    from sas_ros.skills import VocabConfig  # noqa: PLC0415

    bag = Path(__file__).resolve().parents[1] / "bags" / "ant_maze_umaze_diverse"
    vocab, _ = vocabulary_of_mean_length(load_demonstrations(bag), VocabConfig(method="freq", k=16), 10.0)
    return MazeTask(env_id="AntMaze_UMaze-v5"), vocab


def antmaze_loop_rates(task: MazeTask, vocab: Vocabulary, loop: str, hidden: tuple[int, ...], dtype: str,
                       window_s: float, log_dir: str, *,
                       thread_choices: tuple[int, ...] | None = None) -> tuple[float, float]:
    """(env steps/s, updates/s) of one training loop ("serial" or "pipeline") over ``window_s`` at the paper's
    ratio (one update per decision, batch 256, replay 1M), the start-up and one final evaluation episode included."""
    from sas_ros.rl.actor import MazeSkillEnv  # noqa: PLC0415
    from sas_ros.rl.pipeline import PipelineTrainer  # noqa: PLC0415
    from sas_ros.config import TrainConfig  # noqa: PLC0415
    from sas_ros.rl.trainer import DiscreteTrainer  # noqa: PLC0415

    sac = SacConfig(hidden=hidden, batch_size=256, buffer_size=1_000_000, learning_starts=64, matmul_dtype=dtype)
    cfg = TrainConfig(total_steps=10**9, max_wall_s=window_s, eval_every=10**9, eval_episodes=1,
                      checkpoint_every=None, checkpoint_minutes=None, log_dir=log_dir, progress_bar=False,
                      tensorboard=False)
    threads = torch.get_num_threads()
    trainer: DiscreteTrainer | PipelineTrainer
    if loop == "serial":
        trainer = DiscreteTrainer(lambda: SkillEnv(make_env(task), vocab, obs_fn=flatten_observation), sac, cfg,
                                  reset_options=reset_options(task))
    else:
        trainer = PipelineTrainer(MazeSkillEnv.of(task, vocab), sac, cfg, reset_options=reset_options(task),
                                  thread_choices=thread_choices)
    try:
        start = time.perf_counter()
        trainer.run()
        wall = time.perf_counter() - start
    finally:
        trainer.close()
        torch.set_num_threads(threads)
    return trainer.state["step"] / wall, trainer.agent.num_updates / wall


def bench_antmaze_loops(window_s: float) -> dict[str, object]:
    """Headless SaS env-steps/s on sparse AntMaze-UMaze with learning, at the paper's ratio, for each of
    :data:`ANTMAZE_LOOPS` over ``window_s`` of training (:func:`antmaze_loop_rates`)."""
    import tempfile  # noqa: PLC0415

    task, vocab = antmaze_skills()
    out: dict[str, object] = {"sas_antmaze_mean_skill_length": float(vocab.stats()["length_mean"])}
    out["sas_antmaze_sim_only_env_steps_per_s"] = _sim_only_env_steps(task, vocab, window_s)
    out["sas_antmaze_physics_only_env_steps_per_s"] = physics_only_env_steps(task, min(window_s, 3.0))
    with tempfile.TemporaryDirectory() as tmp:
        for loop, hidden, dtype in ANTMAZE_LOOPS:
            name = f"{loop}_{'x'.join(map(str, hidden))}" + ("_bf16" if dtype == "bfloat16" else "")
            if dtype == "bfloat16" and bf16_skip_reason() is not None:
                out[f"sas_antmaze_env_steps_per_s_{name}"] = out[f"sas_antmaze_updates_per_s_{name}"] = None
                continue
            print(f"  {name} ...", file=sys.stderr)  # noqa: T201
            (out[f"sas_antmaze_env_steps_per_s_{name}"],
             out[f"sas_antmaze_updates_per_s_{name}"]) = antmaze_loop_rates(task, vocab, loop, hidden, dtype,
                                                                            window_s, f"{tmp}/{name}")
    new, current = out["sas_antmaze_env_steps_per_s_pipeline_256x256"], out["sas_antmaze_env_steps_per_s_serial_256x256x256x256"]
    out["sas_antmaze_env_steps_per_s"] = new
    out["sas_antmaze_speedup"] = new / current  # type: ignore[operator]
    out["sas_antmaze_minutes_per_1m_steps"] = 1e6 / new / 60.0  # type: ignore[operator]
    # the ratio a loop with one simulator could reach at most: the simulator alone, against the serial trainer
    out["sas_antmaze_speedup_ceiling"] = out["sas_antmaze_sim_only_env_steps_per_s"] / current  # type: ignore[operator]
    out["sas_antmaze_speedup_physics_ceiling"] = out["sas_antmaze_physics_only_env_steps_per_s"] / current  # type: ignore[operator]
    loops = {k.removeprefix("sas_antmaze_env_steps_per_s_pipeline_"): v for k, v in out.items()
             if k.startswith("sas_antmaze_env_steps_per_s_pipeline_") and v is not None}
    out["sas_antmaze_fastest_loop"] = best = max(loops, key=loops.__getitem__)  # type: ignore[arg-type]
    out["sas_antmaze_fastest_speedup"] = loops[best] / current  # type: ignore[operator]
    return out


def _sim_only_env_steps(task: MazeTask, vocab: Vocabulary, window_s: float) -> float:
    """Env steps/s of the same skill env with uniformly random skills and no learning, on one core."""
    env = SkillEnv(make_env(task), vocab, obs_fn=flatten_observation)
    rng = np.random.default_rng(0)
    steps = 0
    start = time.perf_counter()
    try:
        env.reset(seed=0, options=reset_options(task))
        while time.perf_counter() - start < window_s:
            _, _, terminated, truncated, info = env.step(int(rng.integers(len(vocab))))
            steps += int(info["primitive_steps"])
            if terminated or truncated:
                env.reset(options=reset_options(task))
    finally:
        env.close()
    return steps / (time.perf_counter() - start)


def physics_only_env_steps(task: MazeTask, window_s: float, before: Callable[[], object] | None = None) -> float:
    """Env steps/s of MuJoCo alone: ``mj_step`` for an env step's frames, random controls, no Python env around
    it (the rate no loop with one simulator on one core can pass, however lean its env). ``before`` runs
    once the model is built, just before the window starts."""
    import mujoco  # noqa: PLC0415

    env = make_env(task)
    try:
        env.reset(seed=0, options=reset_options(task))
        ant = env.unwrapped.ant_env  # type: ignore[attr-defined]
        model, data, frames = ant.model, ant.data, ant.frame_skip
        rng = np.random.default_rng(0)
        if before is not None:
            before()
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < window_s:
            data.ctrl[:] = rng.uniform(-1.0, 1.0, size=model.nu)
            mujoco.mj_step(model, data, nstep=frames)
            steps += 1
        return steps / (time.perf_counter() - start)
    finally:
        env.close()


# ------------------------------------------------------------------ 3. decision latency
def bench_decision(n: int) -> dict[str, float]:
    agent = SacDiscrete(OBS_DIM, N_SKILLS, SacConfig(), seed=0)
    policy = SkillPolicy.from_weights(agent.policy_weights())
    obs = np.random.default_rng(0).normal(size=(n, OBS_DIM))
    for o in obs[:200]:
        policy.act(o)
    times = np.empty(n)
    for i, o in enumerate(obs):
        t = time.perf_counter()
        policy.act(o)
        times[i] = time.perf_counter() - t
    return {"decision_p50_ms": float(np.percentile(times, 50) * 1e3),
            "decision_p99_ms": float(np.percentile(times, 99) * 1e3)}


@dataclass(frozen=True)
class Section:
    """One benchmark of the run: ``run(quick)`` measures and returns its keys of the last line."""

    title: str
    run: Callable[[bool], dict[str, object]]


def _updates(quick: bool) -> dict[str, object]:  # noqa: FBT001
    return bench_updates(timed_s=1.8 if quick else 21, window_s=0.3 if quick else 1.5, bf16=bf16_skip_reason() is None)


def _sas_vs_sb3(quick: bool) -> dict[str, object]:  # noqa: FBT001
    out: dict[str, object] = bench_sas_env_steps(window_s=3 if quick else 16, learning_starts=256)
    print("SB3 SAC env-steps/s ...", file=sys.stderr)  # noqa: T201
    out |= bench_sb3_env_steps(window_s=3 if quick else 16, learning_starts=256)
    out["sas_vs_sb3"] = out["sas_env_steps_per_s"] / out["sb3_sac_env_steps_per_s"]  # type: ignore[operator]
    return out


def _decision(quick: bool) -> dict[str, object]:  # noqa: FBT001
    return bench_decision(2_000 if quick else 20_000)


def _antmaze_loops(quick: bool) -> dict[str, object]:  # noqa: FBT001
    return bench_antmaze_loops(window_s=4 if quick else 15)


# Run in this order; each is time-bounded so that the whole run stays within ~3 minutes on any CPU.
SECTIONS = (
    Section("updates/s", _updates),
    Section("env-steps/s: SaS, then SB3 SAC", _sas_vs_sb3),
    Section("decision latency", _decision),
    Section("AntMaze env-steps/s: the pipelined loop, then the serial one", _antmaze_loops),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    parser.add_argument("--quick", action="store_true", help="short run for smoke-testing the script")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    t_start = time.perf_counter()
    result: dict[str, object] = {
        "date": time.strftime("%Y-%m-%d", time.gmtime()), "machine": machine(), "cpu_model": cpu_model(),
        "torch_threads": args.threads,
        "torch": torch.__version__, "loadavg_1m_at_start": os.getloadavg()[0],
        "bf16": bf16_skip_reason() or "native",
        "matmul_backend": "onednn" if onednn_matmuls("cpu", SacConfig().matmul_backend) else "torch",
    }
    section_s: dict[str, float] = {}
    for section in SECTIONS:
        print(f"{section.title} ...", file=sys.stderr)  # noqa: T201
        t = time.perf_counter()
        result.update(section.run(args.quick))
        section_s[section.title] = round(time.perf_counter() - t, 1)
    result["loadavg_1m_at_end"] = os.getloadavg()[0]
    result["section_s"] = section_s
    result["wall_s"] = time.perf_counter() - t_start
    print_result(result)


if __name__ == "__main__":
    main()
