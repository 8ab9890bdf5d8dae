from __future__ import annotations

import io
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.nn import functional as F  # noqa: N812

from sas_ros.errors import CheckpointError, ConfigError
from sas_ros.integrity import MAGIC, TRAILER_BYTES, seal
from sas_ros.rl import ReplayBuffer, SacConfig, SacDiscrete, SkillPolicy, policy_weights_path
from sas_ros.rl.sac_discrete import StackedMLP

SMALL = SacConfig(hidden=(32, 32), batch_size=16, learning_starts=0, buffer_size=1000)


def _filled_buffer(obs_dim: int, n_actions: int, n: int = 200, seed: int = 0) -> ReplayBuffer:
    rng = np.random.default_rng(seed)
    buf = ReplayBuffer(obs_dim, 1000, seed=seed)
    for _ in range(n):
        buf.add(rng.normal(size=obs_dim), int(rng.integers(n_actions)), float(rng.random() < 0.2),
                float(rng.choice([0.0, 0.99, 0.99**4])), rng.normal(size=obs_dim))
    return buf


@pytest.mark.parametrize("onednn", [False, True], ids=["torch", "onednn"])
def test_stacked_mlp_backward_matches_autograd(onednn: bool) -> None:
    net = StackedMLP(2, 5, (7, 6), 3, torch.Generator().manual_seed(0), onednn=onednn)
    x = torch.randn(9, 5)
    grad_out = torch.randn(2, 9, 3)
    out, inputs = net.forward_train(x)
    net.backward(grad_out, inputs)
    flat = net.flat.detach().clone().requires_grad_(True)
    ref = net.forward_with(flat, x)
    torch.testing.assert_close(out, ref.detach())
    (ref * grad_out).sum().backward()
    torch.testing.assert_close(net.flat.grad, flat.grad)


def test_stacked_mlp_bfloat16_matmuls_track_the_float32_gradient() -> None:
    """bfloat16 training passes: float32 parameters and gradient, values within bfloat16's precision."""
    net = StackedMLP(2, 5, (64, 64), 3, torch.Generator().manual_seed(0), torch.bfloat16)
    x = torch.randn(32, 5)
    grad_out = torch.randn(2, 32, 3)
    out, inputs = net.forward_train(x)
    net.backward(grad_out, inputs)
    assert out.dtype == net.flat.grad.dtype == torch.float32
    flat = net.flat.detach().clone().requires_grad_(True)
    ref = net.forward_with(flat, x)
    (ref * grad_out).sum().backward()
    torch.testing.assert_close(out, ref.detach(), rtol=0.05, atol=0.05)
    cosine = torch.nn.functional.cosine_similarity(net.flat.grad, flat.grad, dim=0)
    assert cosine > 0.995, cosine  # bfloat16 keeps ~3 significant digits


def test_forward_train_reuses_its_workspace_and_forward_does_not() -> None:
    net = StackedMLP(1, 4, (8,), 2, torch.Generator().manual_seed(0))
    x = torch.randn(6, 4)
    first, _ = net.forward_train(x)
    kept = first.clone()
    second, _ = net.forward_train(x + 1.0)
    assert second.data_ptr() == first.data_ptr()  # one buffer per batch size, no allocation per update
    fresh = net(x)
    torch.testing.assert_close(fresh, kept)
    assert fresh.data_ptr() != second.data_ptr()
    other_size, _ = net.forward_train(x[:3])
    assert other_size.data_ptr() != second.data_ptr()


def _agent_state(agent: SacDiscrete) -> list[torch.Tensor]:
    return [agent.actor.flat, agent.critic.flat, agent.critic_target.flat, agent.log_alpha]


@pytest.mark.parametrize("cfg", [SMALL, replace(SMALL, autotune=False, initial_alpha=0.3, target_update_interval=2),
                                 replace(SMALL, matmul_backend="torch"), replace(SMALL, matmul_backend="onednn")],
                         ids=["autotune", "fixed-alpha", "torch-matmuls", "onednn-matmuls"])
def test_update_gradients_match_the_autograd_path(cfg: SacConfig) -> None:
    """The closed-form critic, actor and temperature gradients of ``update`` equal autograd's on the
    plain losses of ``update_autograd``, and so do the parameters both steps leave."""
    fused, plain = SacDiscrete(4, 3, cfg, seed=1), SacDiscrete(4, 3, cfg, seed=1)
    buf = _filled_buffer(4, 3)
    for _ in range(3):  # move away from the initial point, the same way
        batch = buf.sample(16)
        fused.update(batch)
        plain.update(batch)
    for _ in range(10):  # float32 rounding apart (about 1e-8 here), over ten steps of each path
        batch = buf.sample(16)
        fused_metrics, plain_metrics = fused.update(batch), plain.update_autograd(batch)
        torch.testing.assert_close(fused.critic.flat.grad, plain.critic.flat.grad, rtol=1e-5, atol=1e-7)
        torch.testing.assert_close(fused.actor.flat.grad, plain.actor.flat.grad, rtol=1e-5, atol=1e-7)
        if cfg.autotune:
            torch.testing.assert_close(fused.log_alpha.grad, plain.log_alpha.grad)
        else:
            assert fused.log_alpha.grad is None and plain.log_alpha.grad is None
        assert fused_metrics.keys() == plain_metrics.keys()
        for key, value in fused_metrics.items():
            assert value == pytest.approx(plain_metrics[key], rel=1e-5, abs=1e-6), key
        for a, b in zip(_agent_state(fused), _agent_state(plain)):
            torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-7)
        assert fused.num_updates == plain.num_updates


def test_the_autograd_path_is_the_textbook_sac_discrete() -> None:
    """``update_autograd`` minimises the losses of Christodoulou (2019) with SMDP bootstrap factors."""
    agent = SacDiscrete(4, 3, SMALL, seed=1)
    batch = _filled_buffer(4, 3).sample(16)
    obs, action, reward, discount, next_obs = batch
    with torch.no_grad():
        alpha = agent.alpha
        logp = F.log_softmax(agent.actor(obs)[0], -1)
        next_logp = F.log_softmax(agent.actor(next_obs)[0], -1)
        q, q_next = agent.critic(obs), agent.critic_target(next_obs).min(0).values
        y = reward + discount * (next_logp.exp() * (q_next - alpha * next_logp)).sum(-1)
        qf_loss = sum(F.mse_loss(q[i].gather(1, action[:, None]).squeeze(1), y) for i in range(2))
        actor_loss = (logp.exp() * (alpha * logp - q.min(0).values)).sum(-1).mean()
        entropy = -(logp.exp() * logp).sum(-1).mean()
    metrics = agent.update_autograd(batch)
    assert metrics["losses/qf_loss"] == pytest.approx(float(qf_loss), rel=1e-5)
    assert metrics["losses/actor_loss"] == pytest.approx(float(actor_loss), rel=1e-5, abs=1e-6)
    assert metrics["losses/entropy"] == pytest.approx(float(entropy), rel=1e-5)
    assert metrics["losses/alpha_loss"] == pytest.approx(alpha * (float(entropy) - agent.target_entropy), rel=1e-5)
    assert agent.log_alpha.grad == pytest.approx(alpha * (float(entropy) - agent.target_entropy), rel=1e-5)


def test_update_metrics_and_target_polyak() -> None:
    cfg = SacConfig(hidden=(16,), batch_size=8, tau=0.5)
    agent = SacDiscrete(4, 3, cfg, seed=0)
    before = agent.critic_target.flat.clone()
    metrics = agent.update(_filled_buffer(4, 3).sample(8))
    assert set(metrics) >= {"losses/qf1_loss", "losses/qf2_loss", "losses/actor_loss", "losses/alpha",
                            "losses/alpha_loss", "losses/entropy"}
    assert all(math.isfinite(v) for v in metrics.values())
    assert agent.num_updates == 1
    torch.testing.assert_close(agent.critic_target.flat, 0.5 * before + 0.5 * agent.critic.flat)
    assert agent.target_entropy == pytest.approx(0.98 * math.log(3))


def test_fixed_temperature_stays() -> None:
    agent = SacDiscrete(4, 3, SacConfig(hidden=(16,), autotune=False, initial_alpha=0.2), seed=0)
    agent.update(_filled_buffer(4, 3).sample(8))
    assert agent.alpha == pytest.approx(0.2)


def test_predict_single_and_batch() -> None:
    agent = SacDiscrete(4, 5, SMALL, seed=0)
    a = agent.predict(np.zeros(4))
    assert isinstance(a, int) and 0 <= a < 5
    batch = agent.predict(np.zeros((7, 4)), deterministic=True)
    assert isinstance(batch, np.ndarray) and batch.shape == (7,)
    with pytest.raises(ConfigError, match="shape"):
        agent.predict(np.zeros(3))


def _train(seed: int) -> tuple[SacDiscrete, np.ndarray]:
    agent = SacDiscrete(4, 3, SMALL, seed=seed)
    buf = _filled_buffer(4, 3, seed=seed)
    agent.learn(buf, 20)
    obs = np.random.default_rng(0).normal(size=(50, 4))
    return agent, np.array([agent.predict(o) for o in obs])


def test_same_seed_same_actions() -> None:
    # SB3-style (tests/test_deterministic.py): train twice from one seed, compare the sampled actions
    a1, actions1 = _train(3)
    a2, actions2 = _train(3)
    assert np.array_equal(actions1, actions2)
    torch.testing.assert_close(a1.actor.flat, a2.actor.flat, rtol=0, atol=0)
    _, actions3 = _train(4)
    assert not np.array_equal(actions1, actions3)


def test_policy_weights_roundtrip_matches_agent() -> None:
    agent = SacDiscrete(4, 6, SMALL, seed=0)
    agent.learn(_filled_buffer(4, 6), 5)
    policy = SkillPolicy.from_weights(agent.policy_weights())
    assert policy.version == agent.num_updates == 5
    assert (policy.obs_dim, policy.n_actions) == (4, 6)
    obs = np.random.default_rng(1).normal(size=(20, 4)).astype(np.float32)
    with torch.no_grad():
        ref = agent.actor(torch.from_numpy(obs))[0].numpy()
    np.testing.assert_allclose(policy.logits(obs), ref, rtol=1e-5, atol=1e-5)
    assert [policy.act(o) for o in obs] == list(agent.predict(obs, deterministic=True))
    sampled = {policy.act(obs[0], deterministic=False) for _ in range(200)}
    assert sampled <= set(range(6)) and len(sampled) > 1


def test_every_checkpoint_has_the_policy_weights_beside_it(tmp_path: Path) -> None:
    agent = SacDiscrete(4, 6, SMALL, seed=0)
    agent.learn(_filled_buffer(4, 6), 3)
    checkpoint = tmp_path / "learner.ckpt"
    agent.save(checkpoint)
    weights = policy_weights_path(checkpoint)
    assert weights == tmp_path / "learner.policy.npz"
    assert weights.read_bytes() == agent.policy_weights()
    assert SkillPolicy.from_file(weights).version == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["learner.ckpt", "learner.policy.npz"]  # no .tmp left


def test_policy_from_file_names_what_it_was_given(tmp_path: Path) -> None:
    checkpoint = tmp_path / "learner.ckpt"
    SacDiscrete(4, 3, SMALL).save(checkpoint)
    with pytest.raises(CheckpointError, match=r"learner.ckpt is a learner checkpoint .*beside it, .*learner.policy.npz$"):
        SkillPolicy.from_file(checkpoint)
    with pytest.raises(CheckpointError, match="policy weights file not found: .*missing.npz"):
        SkillPolicy.from_file(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"junk")
    with pytest.raises(CheckpointError, match="junk.npz: policy weights are not a readable npz blob"):
        SkillPolicy.from_file(tmp_path / "junk.npz")


def _blob(**arrays: np.ndarray) -> bytes:
    out = io.BytesIO()
    np.savez(out, **arrays)  # type: ignore[arg-type]
    return seal(out.getvalue())


def test_policy_weights_rejects_malformed() -> None:
    good = dict(np.load(io.BytesIO(SacDiscrete(4, 3, SMALL).policy_weights())))
    with pytest.raises(CheckpointError, match="npz"):
        SkillPolicy.from_weights(b"not a zip")
    with pytest.raises(CheckpointError, match="format"):
        SkillPolicy.from_weights(_blob(**{**good, "format": np.array(99)}))
    with pytest.raises(CheckpointError, match="lack"):
        SkillPolicy.from_weights(_blob(**{k: v for k, v in good.items() if k != "version"}))
    with pytest.raises(CheckpointError, match="layer 1"):
        SkillPolicy.from_weights(_blob(**{**good, "w1": np.zeros((5, 5), dtype=np.float32)}))
    with pytest.raises(CheckpointError, match="non-finite"):
        SkillPolicy.from_weights(_blob(**{**good, "b0": np.full_like(good["b0"], np.nan)}))
    # object arrays need pickle, which the loader refuses
    with pytest.raises(CheckpointError):
        SkillPolicy.from_weights(_blob(**{**good, "w0": np.array([object()], dtype=object)}))
    with pytest.raises(CheckpointError, match="obs_dim must be one integer, got <U1 of shape"):
        SkillPolicy.from_weights(_blob(**{**good, "obs_dim": np.array("x")}))
    with pytest.raises(CheckpointError, match="layer 0 missing, not floats"):
        SkillPolicy.from_weights(_blob(**{**good, "w0": good["w0"].astype("U8")}))


def _flip(data: bytes, seed: int, n: int = 20, span: tuple[int, int] | None = None) -> bytes:
    """``data`` with ``n`` distinct bytes (in ``span``, default all) inverted."""
    start, stop = span or (0, len(data))
    damaged = bytearray(data)
    for i in np.random.default_rng(seed).choice(np.arange(start, stop), size=n, replace=False):
        damaged[i] ^= 0xFF
    return bytes(damaged)


@pytest.mark.parametrize("seed", range(5))
def test_a_checkpoint_or_weights_file_with_20_flipped_bytes_is_refused_in_one_line(seed: int, tmp_path: Path) -> None:
    agent, buf = SacDiscrete(4, 3, SMALL, seed=0), _filled_buffer(4, 3)
    agent.learn(buf, 2)
    checkpoint = tmp_path / "learner.ckpt"
    agent.save(checkpoint, replay=buf)
    checkpoint.write_bytes(_flip(checkpoint.read_bytes(), seed))
    with pytest.raises(CheckpointError, match="damaged") as refused:
        SacDiscrete.load_with_extra(checkpoint)
    assert "\n" not in str(refused.value)
    weights = policy_weights_path(checkpoint)
    weights.write_bytes(_flip(weights.read_bytes(), seed))
    with pytest.raises(CheckpointError, match="damaged") as refused:
        SkillPolicy.from_file(weights)
    assert "\n" not in str(refused.value) and str(refused.value).startswith(f"{weights}: ")


def test_a_damaged_or_missing_checksum_is_refused(tmp_path: Path) -> None:
    checkpoint = _saved(tmp_path)
    data = checkpoint.read_bytes()
    magic = (len(data) - TRAILER_BYTES, len(data) - TRAILER_BYTES + len(MAGIC))
    checkpoint.write_bytes(_flip(data, 0, n=3, span=magic))  # the seal unrecognisable: v3 says it had one
    with pytest.raises(CheckpointError, match=r"ok.pt is damaged: the sha256 it ends in is missing or unreadable"):
        SacDiscrete.load(checkpoint)
    checkpoint.write_bytes(data[:-TRAILER_BYTES])
    with pytest.raises(CheckpointError, match="missing or unreadable"):
        SacDiscrete.load(checkpoint)
    checkpoint.write_bytes(_flip(data, 0, n=1, span=(len(data) - 32, len(data))))  # the digest itself
    with pytest.raises(CheckpointError, match="no longer matches the sha256"):
        SacDiscrete.load(checkpoint)
    blob = SacDiscrete(4, 3, SMALL).policy_weights()
    with pytest.raises(CheckpointError, match="missing or unreadable"):
        SkillPolicy.from_weights(blob[:-TRAILER_BYTES])
    with pytest.raises(CheckpointError, match="no longer matches the sha256 they carry"):
        SkillPolicy.from_weights(_flip(blob, 1, n=1))


def test_files_from_before_checksums_load_with_a_warning(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    state = torch.load(_saved(tmp_path), weights_only=True)
    state["agent"]["format"] = "sas_ros.sac_discrete/v2"
    torch.save(state, tmp_path / "v2.pt")
    agent, _ = SacDiscrete.load(tmp_path / "v2.pt")
    assert agent.n_actions == 3
    assert "v2.pt: a sas_ros.sac_discrete/v2 checkpoint, written before checkpoints carried a checksum" in caplog.text
    arrays = dict(np.load(io.BytesIO(agent.policy_weights())))
    out = io.BytesIO()
    np.savez(out, **{**arrays, "format": np.array(1, dtype=np.int64)})  # type: ignore[arg-type]
    (tmp_path / "v1.npz").write_bytes(out.getvalue())
    policy = SkillPolicy.from_file(tmp_path / "v1.npz")
    assert not policy.checksummed and policy.n_actions == 3
    assert "v1.npz: policy weights of format 1, written before weights carried a checksum" in caplog.text
    assert SkillPolicy.from_weights(agent.policy_weights()).checksummed


def test_checkpoint_roundtrip_resumes_identically(tmp_path: Path) -> None:
    agent = SacDiscrete(4, 3, SMALL, seed=0)
    buf = _filled_buffer(4, 3)
    agent.learn(buf, 5)
    path = tmp_path / "ckpt.pt"
    agent.save(path, replay=buf, extra={"step": 123})
    loaded, loaded_buf, extra = SacDiscrete.load_with_extra(path)
    assert extra == {"step": 123}
    assert loaded_buf is not None and len(loaded_buf) == len(buf)
    assert loaded.num_updates == 5 and loaded.config == agent.config
    # continuing both gives the same weights (optimiser moments, temperature and sampler restored)
    agent.learn(buf, 3)
    loaded.learn(loaded_buf, 3)
    torch.testing.assert_close(loaded.actor.flat, agent.actor.flat, rtol=0, atol=0)
    torch.testing.assert_close(loaded.critic_target.flat, agent.critic_target.flat, rtol=0, atol=0)
    assert loaded.alpha == agent.alpha
    assert loaded.predict(np.zeros(4)) == agent.predict(np.zeros(4))


V1_CHECKPOINT = Path(__file__).parent / "checkpoints" / "sac_discrete_v1.pt"
"""Written by the v1 code (three Adam optimizers): 4 obs, 3 skills, hidden (16,), 5 updates."""


def test_v1_checkpoint_loads_into_the_one_optimizer() -> None:
    v1 = torch.load(V1_CHECKPOINT, weights_only=True)["agent"]
    assert v1["format"] == "sas_ros.sac_discrete/v1"
    agent, _ = SacDiscrete.load(V1_CHECKPOINT)
    assert agent.num_updates == 5
    state = agent.optimizer.state_dict()["state"]
    for index, name in enumerate(("actor_opt", "critic_opt", "alpha_opt")):
        old = v1[name]["state"][0]
        for key in ("step", "exp_avg", "exp_avg_sq"):
            torch.testing.assert_close(state[index][key], old[key], rtol=0, atol=0)
    before = agent.actor.flat.clone()
    agent.update(_filled_buffer(4, 3).sample(8))
    assert not torch.equal(agent.actor.flat, before)
    assert float(agent.optimizer.state_dict()["state"][2]["step"]) == 6  # the temperature stepped too


def test_checkpoint_without_replay(tmp_path: Path) -> None:
    SacDiscrete(4, 3, SMALL).save(tmp_path / "c.pt")
    agent, buf = SacDiscrete.load(tmp_path / "c.pt")
    assert buf is None and agent.n_actions == 3


def test_load_rejects_malformed(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="does not exist"):
        SacDiscrete.load(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"\x00junk")
    with pytest.raises(CheckpointError, match="not a readable"):
        SacDiscrete.load(tmp_path / "junk.pt")
    (tmp_path / "pickled.pt").write_bytes(b"\x80\x02\xa1junk")  # a pickle opcode the weights-only reader refuses
    with pytest.raises(CheckpointError, match=r"not a readable sas_ros checkpoint .*refused it \(Unsupported operand 161\)$"):
        SacDiscrete.load(tmp_path / "pickled.pt")
    (tmp_path / "empty.pt").write_bytes(b"")
    with pytest.raises(CheckpointError, match="not a readable sas_ros checkpoint .*: EOFError$"):
        SacDiscrete.load(tmp_path / "empty.pt")
    torch.save({"agent": {"format": "other/v0"}}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="format"):
        SacDiscrete.load(tmp_path / "other.pt")
    state = torch.load(_saved(tmp_path), weights_only=True)
    del state["agent"]["critic"]
    torch.save(state, tmp_path / "partial.pt")
    with pytest.raises(CheckpointError, match="malformed"):
        SacDiscrete.load(tmp_path / "partial.pt")


def _saved(tmp_path: Path) -> Path:
    path = tmp_path / "ok.pt"
    SacDiscrete(4, 3, SMALL).save(path)
    return path


class _Evil:
    def __reduce__(self) -> tuple[object, tuple[str]]:
        return (print, ("pwned",))


def test_load_refuses_arbitrary_pickle(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    torch.save({"agent": _Evil()}, tmp_path / "evil.pt")
    with pytest.raises(CheckpointError):
        SacDiscrete.load(tmp_path / "evil.pt")
    assert "pwned" not in capsys.readouterr().out


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"gamma": 1.5}, "gamma"), ({"tau": 0.0}, "tau"), ({"hidden": ()}, "hidden"),
     ({"target_entropy_scale": 1.5}, "target_entropy_scale"), ({"batch_size": 0}, "batch_size"),
     ({"device": "nonsense"}, "device"), ({"learning_starts": -1}, "learning_starts"),
     ({"matmul_backend": "mkl"}, "matmul_backend must be one of")],
)
def test_config_validation(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        SacConfig(**kwargs)  # type: ignore[arg-type]


def test_config_from_dict() -> None:
    assert SacConfig.from_dict({"hidden": [8, 8]}).hidden == (8, 8)
    assert SacConfig.from_dict(SacConfig().to_dict()) == SacConfig()
    with pytest.raises(ConfigError, match="unknown"):
        SacConfig.from_dict({"lr_actor": 1.0})


def test_bfloat16_is_emulated_on_cpus_without_amx_or_avx512_bf16() -> None:
    from sas_ros.rl import bfloat16_emulated

    amd_avx2 = "processor\t: 0\nmodel name\t: AMD EPYC\nflags\t\t: fpu sse2 avx fma avx2\n"
    sapphire_rapids = "processor\t: 0\nflags\t\t: avx2 avx512f avx512_bf16 amx_bf16 amx_tile\n"
    assert bfloat16_emulated("cpu", amd_avx2)
    assert not bfloat16_emulated("cpu", sapphire_rapids)
    assert not bfloat16_emulated("cpu", "flags\t\t: avx512_bf16\n")
    assert not bfloat16_emulated("cuda", amd_avx2)  # a GPU's own bfloat16 units, whatever the CPU


def test_onednn_matmuls_where_mkl_would_not_run_avx512() -> None:
    from sas_ros.rl.sac_discrete import onednn_matmuls

    zen5 = "processor\t: 0\nvendor_id\t: AuthenticAMD\nflags\t\t: avx2 avx512f avx512_bf16\n"
    zen3 = "processor\t: 0\nvendor_id\t: AuthenticAMD\nflags\t\t: avx2 fma\n"
    sapphire_rapids = "processor\t: 0\nvendor_id\t: GenuineIntel\nflags\t\t: avx2 avx512f amx_tile\n"
    assert onednn_matmuls("cpu", "auto", cpuinfo=zen5)
    assert not onednn_matmuls("cpu", "auto", cpuinfo=zen3) and not onednn_matmuls("cpu", "auto", cpuinfo=sapphire_rapids)
    assert not onednn_matmuls("cpu", "auto", "bfloat16", zen5)  # torch's bfloat16 matmuls are oneDNN's already
    assert onednn_matmuls("cpu", "onednn", cpuinfo=zen3) and not onednn_matmuls("cpu", "torch", cpuinfo=zen5)
    assert not onednn_matmuls("cuda", "auto", cpuinfo=zen5)
    with pytest.raises(ConfigError, match="needs a CPU device"):
        onednn_matmuls("cuda", "onednn", cpuinfo=zen5)
