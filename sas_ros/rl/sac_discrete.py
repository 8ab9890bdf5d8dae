"""SAC-discrete (Christodoulou 2019) over a discrete skill vocabulary, built for small CPUs.

Read top to bottom (the config, SacConfig, is in :mod:`sas_ros.config`): networks → the agent (``update`` = critic step,
actor step, temperature step; ``update_autograd``, the same losses written plainly for
autograd) → weights for the policy → checkpoints.

Discrete SAC takes every expectation over the policy's action probabilities
exactly instead of sampling. With SMDP transitions (see :mod:`sas_ros.rl.smdp`)
the critic target is ``y = R + d · Σ_a π(a|s') (min_i Q̄_i(s', a) − α log π(a|s'))``
where ``d`` is the stored bootstrap factor (γ^L, or 0 on termination).

Efficiency (the update is matmul-bound; see bench/learning.py):

- the twin critics are one stacked module: each layer is one ``baddbmm`` over a
  (2, in, out) weight instead of two separate linear layers (in oneDNN's kernels, one
  matmul per network with its bias and ReLU fused in);
- the actor loss reuses the detached Q(s, ·) of the critic pass instead of a
  second critic forward (the critic weights differ by one Adam step; the usual
  trade in fast SAC implementations);
- each network's weights are one flat tensor, so Polyak averaging is one kernel, and one fused Adam
  steps actor, critics and temperature together (one optimizer step call per update);
- layer views of the flat tensors are sliced once and kept, not per pass;
- inference for one observation runs in numpy without autograd (:class:`sas_ros.rl.policy.SkillPolicy`).
"""

from __future__ import annotations

import io
import logging
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812 - torch's own convention

from sas_ros.config import MATMUL_DTYPE_NAMES, SacConfig
from sas_ros.errors import CheckpointError, ConfigError
from sas_ros.files import atomic_path, atomic_write
from sas_ros.integrity import MISMATCH, OK, file_seal_status, seal, seal_file
from sas_ros.machine import cpu_fields
from sas_ros.rl.policy import WEIGHTS_FORMAT, policy_weights_path
from sas_ros.rl.replay import Batch, ReplayBuffer

if TYPE_CHECKING:
    from typing_extensions import Self

CHECKPOINT_FORMAT = "sas_ros.sac_discrete/v3"
"""v3: the file ends in a sha256 of its content (:mod:`sas_ros.integrity`); v2: one optimizer state
for actor, critics and temperature (v1 had three). v1 and v2 are still read, unchecked, with a warning."""
CHECKPOINT_FORMATS_READ = ("sas_ros.sac_discrete/v1", "sas_ros.sac_discrete/v2", CHECKPOINT_FORMAT)
UNSEALED_CHECKPOINT_FORMATS = CHECKPOINT_FORMATS_READ[:2]
MATMUL_DTYPES = {"float32": torch.float32, "bfloat16": torch.bfloat16}
assert tuple(MATMUL_DTYPES) == MATMUL_DTYPE_NAMES  # noqa: S101 - the torch dtype of each name SacConfig accepts
NATIVE_BF16_CPU_FLAGS = ("amx_bf16", "avx512_bf16")  # /proc/cpuinfo: CPUs with bfloat16 matmul instructions

log = logging.getLogger(__name__)


def bfloat16_emulated(device: str, cpuinfo: str | None = None) -> bool:
    """True when bfloat16 matmuls on ``device`` would be emulated: a CPU without AMX or AVX512-BF16
    (``cpuinfo``: the text of /proc/cpuinfo, read when None). Emulated bfloat16 is tens of times
    slower than float32 (docs/benchmarks.md, "bench/learning.py")."""
    if torch.device(device).type != "cpu":
        return False
    fields = cpu_fields(cpuinfo)
    if not fields:
        return False  # not Linux: nothing to tell
    return not set(fields.get("flags", "").split()).intersection(NATIVE_BF16_CPU_FLAGS)


_ONEDNN_LINEAR = getattr(torch.ops.mkldnn, "_linear_pointwise", None)
"""oneDNN's ``x @ w.T + b`` on dense tensors (the op torch's CPU compiler calls), or None in a build without it."""


def onednn_matmuls(device: str, backend: str, dtype: str = "float32", cpuinfo: str | None = None) -> bool:
    """Whether the training matmuls run in oneDNN's kernels for SacConfig's ``matmul_backend`` on ``device``.

    ``auto`` picks oneDNN for float32 on a CPU with AVX-512 that is not Intel's: torch's BLAS there, MKL,
    dispatches its AVX-512 kernels on Intel CPUs only, where oneDNN picks kernels by instruction set (about
    twice MKL's float32 rate on Zen 5, docs/benchmarks.md). torch runs bfloat16 matmuls in oneDNN already.
    ``cpuinfo``: the text of /proc/cpuinfo, read when None.
    """
    if backend == "torch":
        return False
    if torch.device(device).type != "cpu" or _ONEDNN_LINEAR is None or not torch.backends.mkldnn.is_available():
        if backend == "onednn":
            msg = f"matmul_backend 'onednn' needs a CPU device and a torch build with oneDNN (device {device!r})"
            raise ConfigError(msg)
        return False
    if backend == "onednn":
        return True
    fields = cpu_fields(cpuinfo)
    return dtype == "float32" and "avx512f" in fields.get("flags", "").split() and fields.get("vendor_id") != "GenuineIntel"


def _linear(x: torch.Tensor, w_t: torch.Tensor, bias: torch.Tensor | None = None, *, relu: bool = False) -> torch.Tensor:
    """oneDNN's ``x @ w_t.T (+ bias)(, ReLU)`` as one kernel, into a fresh tensor (it takes no ``out``)."""
    assert _ONEDNN_LINEAR is not None  # noqa: S101 - onednn_matmuls checked it
    return _ONEDNN_LINEAR(x, w_t, bias, "relu" if relu else "none", [], "")


# ---------------------------------------------------------------------------------------------
# Networks
# ---------------------------------------------------------------------------------------------
_COMPUTE_FLAT = ("compute_flat", 0, 0)


class StackedMLP(nn.Module):
    """``n`` independent ReLU MLPs ``in → hidden... → out`` evaluated together, with a hand-written backward.

    All weights live in one flat parameter ``flat`` (so Adam and Polyak averaging are one kernel
    each); layer ``i`` is the view ``weight(i)`` (n, in, out) plus ``bias(i)`` (n, 1, out), and one
    ``baddbmm`` evaluates it for all ``n`` networks. ``forward(x)`` maps a shared input (B, in) to
    (n, B, out). Training uses :meth:`forward_train` + :meth:`backward`, which keep the layer
    inputs and write the gradient straight into ``flat.grad``: on CPU this avoids autograd's
    bookkeeping and its slow non-contiguous ReLU-backward path after ``bmm``. A test checks the
    gradients against autograd.

    Training passes write into a workspace of tensors kept from call to call (one set per batch
    size): a freshly allocated activation of a few hundred KB is page-faulted in on every update
    (glibc hands such blocks back to the OS), which cost more than the matmuls that fill it here.
    So the outputs of :meth:`forward_train` are valid until its next call with the same batch size;
    :meth:`forward` allocates fresh ones.

    With ``onednn`` the training passes run one network at a time in oneDNN's kernels, bias and ReLU
    fused into each layer's matmul. oneDNN writes no ``out=``, so a stacked layout would cost a copy of
    every activation and gradient; the layer inputs are then kept per network (``inputs[layer][net]``).
    """

    def __init__(self, n: int, in_dim: int, hidden: tuple[int, ...], out_dim: int, gen: torch.Generator,
                 compute_dtype: torch.dtype = torch.float32, *, onednn: bool = False) -> None:
        super().__init__()
        self.compute_dtype = compute_dtype
        """dtype of the training passes' matmuls (``flat`` and its gradient stay float32)."""
        self.onednn = onednn
        """Whether the training passes' matmuls run in oneDNN's kernels (:func:`onednn_matmuls`)."""
        dims = (in_dim, *hidden, out_dim)
        self.n = n
        self.dims = dims
        self._spans: list[tuple[int, tuple[int, int, int], int, tuple[int, int, int]]] = []
        offset, chunks = 0, []
        for a, b in zip(dims[:-1], dims[1:]):
            w_shape, b_shape = (n, a, b), (n, 1, b)
            self._spans.append((offset, w_shape, offset + n * a * b, b_shape))
            bound = 1.0 / math.sqrt(a)  # nn.Linear's default init, from an explicit generator
            chunks.append((torch.rand(n * a * b + n * b, generator=gen) * 2.0 - 1.0) * bound)
            offset += n * a * b + n * b
        self.flat = nn.Parameter(torch.cat(chunks), requires_grad=False)
        self.flat.grad = torch.zeros_like(self.flat)
        self._workspace: dict[tuple[str, int, int], torch.Tensor] = {}
        """Training-pass tensors; ``COMPUTE_FLAT`` is ``flat`` in ``compute_dtype`` as of the last
        :meth:`forward_train` (what :meth:`backward` differentiates). A plain dict: no module state."""
        self._view_cache: dict[tuple[int, torch.dtype, torch.device], list[tuple[torch.Tensor, torch.Tensor]]] = {}
        """Layer views of the flat tensors in use, by storage (see :meth:`_views`)."""

    def _buffer(self, kind: str, layer: int, shape: tuple[int, ...], like: torch.Tensor,
                dtype: torch.dtype | None = None) -> torch.Tensor:
        """The workspace tensor for (kind, layer, batch size), of ``like``'s device and dtype (or ``dtype``),
        reallocated only when one of them or the shape changes.

        ``shape`` is (n, batch, width) for activations, or ``flat``'s shape (batch size 0).
        """
        dtype = like.dtype if dtype is None else dtype
        key = (kind, layer, shape[1] if len(shape) == 3 else 0)  # noqa: PLR2004 - (n, batch, width)
        buf = self._workspace.get(key)
        if buf is None or buf.shape != shape or buf.device != like.device or buf.dtype != dtype:
            buf = self._workspace[key] = torch.empty(shape, dtype=dtype, device=like.device)
        return buf

    def _views(self, t: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(weight, bias) views per layer of a tensor laid out as ``flat``.

        Cached by storage: an update slices ~75 views (~0.2 ms), always of the same few tensors
        (``flat``, its gradient, their compute-dtype copies). A cached view keeps its storage alive,
        so an address is not reused while cached; the cache is small and bounded. A tensor that
        requires grad (autograd references in tests) is sliced afresh: a cached view would carry
        the autograd state of the call that made it.
        """
        if t.requires_grad:
            return self._slice(t)
        key = (t.data_ptr(), t.dtype, t.device)
        views = self._view_cache.get(key)
        if views is None:
            if len(self._view_cache) >= 8:  # noqa: PLR2004 - flat, grad and copies, after a device move at most
                self._view_cache.clear()
            views = self._view_cache[key] = self._slice(t)
        return views

    def _slice(self, t: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return [
            (t[w_off : w_off + math.prod(w_shape)].view(w_shape), t[b_off : b_off + math.prod(b_shape)].view(b_shape))
            for w_off, w_shape, b_off, b_shape in self._spans
        ]

    def layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(weight (n, in, out), bias (n, 1, out)) views of ``flat`` per layer."""
        return self._views(self.flat)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self._forward(x, reuse=False)[0]

    def forward_train(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """Output (n, B, out) and the inputs of every layer (for :meth:`backward`); no autograd graph.

        Both live in the workspace (with ``onednn``, fresh tensors): valid until the next ``forward_train`` with
        the same batch size.
        """
        return self._forward(x, reuse=True)

    def _forward(self, x: torch.Tensor, *, reuse: bool) -> tuple[torch.Tensor, list[torch.Tensor]]:
        with torch.no_grad():
            flat: torch.Tensor = self.flat
            if reuse and self.compute_dtype != flat.dtype:
                # one cast for all layers, into a kept buffer (so its layer views stay cached)
                flat = self._buffer("compute_flat", 0, tuple(flat.shape), flat, self.compute_dtype).copy_(flat)
                x = x.to(self.compute_dtype)
            if reuse:
                self._workspace[_COMPUTE_FLAT] = flat
                if self.onednn:
                    return self._forward_onednn(x, flat)
            h = x.unsqueeze(0).expand(self.n, -1, -1)
            rows = x.shape[0]
            inputs = []
            layers = self._views(flat)
            last = len(layers) - 1
            for i, (w, b) in enumerate(layers):
                inputs.append(h)
                if reuse:
                    h = torch.bmm(h, w, out=self._buffer("forward", i, (self.n, rows, w.shape[2]), flat))
                else:
                    h = torch.bmm(h, w)
                h = h.add_(b)
                if i < last:
                    h = h.clamp_min_(0.0)  # relu_, without its extra dispatch
            return h.float(), inputs

    def _forward_onednn(self, x: torch.Tensor, flat: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        layers = self._views(flat)
        last = len(layers) - 1
        inputs: list[list[torch.Tensor]] = [[] for _ in layers]
        outs = []
        for k in range(self.n):
            h = x
            for i, (w, b) in enumerate(layers):
                inputs[i].append(h)
                h = _linear(h, w[k].T, b[k, 0], relu=i < last)
            outs.append(h)
        return torch.stack(outs).float(), inputs  # per network: see the class

    def forward_with(self, flat: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """The networks with parameters ``flat`` (laid out as :attr:`flat`), in plain differentiable ops.

        The definition that :meth:`forward_train` + :meth:`backward` compute in closed form: give a
        ``flat`` that requires grad and autograd differentiates through it. Always float32.
        """
        h = x.unsqueeze(0).expand(self.n, -1, -1)
        layers = self._views(flat)
        for i, (w, b) in enumerate(layers):
            h = h @ w + b
            if i < len(layers) - 1:
                h = torch.relu(h)
        return h

    def backward(self, grad_out: torch.Tensor, inputs: list[torch.Tensor]) -> None:
        """Write d loss / d ``flat`` into ``flat.grad`` from d loss / d output (n, B, out) of :meth:`forward_train`.

        ``inputs`` may hold the first rows of a larger forward batch (``grad_out`` then covers those rows).
        """
        assert self.flat.grad is not None and _COMPUTE_FLAT in self._workspace  # noqa: S101 - set in __init__ / forward_train
        with torch.no_grad():
            flat = self._workspace[_COMPUTE_FLAT]
            g = grad_out.to(flat.dtype)
            rows = g.shape[1]
            layers = self._views(flat)
            grad = self.flat.grad
            if flat.dtype != grad.dtype:
                grad = self._buffer("grad_flat", 0, tuple(flat.shape), flat)
            grads = self._views(grad)
            if self.onednn:
                self._backward_onednn(g, inputs, layers, grads)
            else:
                for i in range(len(layers) - 1, -1, -1):
                    (w, _), (gw, gb), h = layers[i], grads[i], inputs[i][:, :rows]
                    torch.bmm(h.transpose(1, 2), g, out=gw)
                    torch.sum(g, 1, keepdim=True, out=gb)
                    if i > 0:
                        shape = (self.n, rows, w.shape[1])
                        g = torch.bmm(g, w.transpose(1, 2), out=self._buffer("grad_input", i, shape, g))
                        # ReLU': h = relu(z) > 0 iff z > 0
                        g = torch.ops.aten.threshold_backward.grad_input(
                            g, h, 0.0, grad_input=self._buffer("grad_relu", i, shape, g),
                        )
            if grad is not self.flat.grad:
                self.flat.grad.copy_(grad)

    def _backward_onednn(self, g: torch.Tensor, inputs: list[torch.Tensor], layers: list[tuple[torch.Tensor, torch.Tensor]],
                         grads: list[tuple[torch.Tensor, torch.Tensor]]) -> None:
        """:meth:`backward` one network at a time, from the per-network ``inputs`` of :meth:`_forward_onednn`."""
        rows = g.shape[1]
        for k in range(self.n):
            gk = g[k]
            for i in range(len(layers) - 1, -1, -1):
                (w, _), (gw, gb), h = layers[i], grads[i], inputs[i][k][:rows]
                gw[k].copy_(_linear(h.T, gk.T))  # h^T g
                torch.sum(gk, 0, keepdim=True, out=gb[k])
                if i > 0:  # g w^T, then ReLU'
                    gk = torch.ops.aten.threshold_backward(_linear(gk, w[k]), h, 0.0)


# ---------------------------------------------------------------------------------------------
# Agent
# ---------------------------------------------------------------------------------------------
def _load_failure(err: Exception) -> str:
    """torch.load's reason in one line. A weights-only refusal keeps only what it refused: torch's
    advice around it, to load with weights_only=False, would run the file's pickled code."""
    text = str(err)
    marker = "WeightsUnpickler error:"
    if marker in text:
        refused = text.split(marker, 1)[1].strip().split("\n\n", 1)[0]
        return f"torch.load(weights_only=True) refused it ({' '.join(refused.split())})"
    return f"{type(err).__name__}: {' '.join(text.split())}" if text else type(err).__name__


class SacDiscrete:
    """SAC-discrete with twin critics, target critics and automatic temperature.

    Args:
        obs_dim: length of the flat observation.
        n_actions: number of discrete actions (skills in the vocabulary).
        config: hyperparameters.
        seed: seeds the weight initialisation and action sampling (nothing global is seeded).
    """

    def __init__(self, obs_dim: int, n_actions: int, config: SacConfig | None = None, seed: int = 0) -> None:
        if obs_dim < 1 or n_actions < 1:
            msg = f"obs_dim and n_actions must be >= 1, got {obs_dim} and {n_actions}"
            raise ConfigError(msg)
        self.config = cfg = config if config is not None else SacConfig()
        self.obs_dim = int(obs_dim)
        self.n_actions = int(n_actions)
        self.seed = int(seed)
        self.device = torch.device(cfg.device)
        gen = torch.Generator().manual_seed(self.seed)
        dtype = MATMUL_DTYPES[cfg.matmul_dtype]
        self.onednn = onednn_matmuls(cfg.device, cfg.matmul_backend, cfg.matmul_dtype)
        """Whether the updates' matmuls run in oneDNN's kernels (SacConfig.matmul_backend)."""
        self.actor = StackedMLP(1, obs_dim, cfg.hidden, n_actions, gen, dtype, onednn=self.onednn).to(self.device)
        self.critic = StackedMLP(2, obs_dim, cfg.hidden, n_actions, gen, dtype, onednn=self.onednn).to(self.device)
        self.critic_target = StackedMLP(2, obs_dim, cfg.hidden, n_actions, gen, dtype, onednn=self.onednn).to(self.device)
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.critic_target.requires_grad_(False)
        self.log_alpha = torch.tensor(math.log(cfg.initial_alpha), device=self.device)
        self.target_entropy = cfg.target_entropy_scale * math.log(n_actions)
        # One Adam for all three (they share lr): one step call and one fused kernel per update; each
        # step call's Python side costs ~140 µs here, about half a 256-wide layer's matmul.
        fused = self.device.type in ("cpu", "cuda")
        self.optimizer = torch.optim.Adam([self.actor.flat, self.critic.flat, self.log_alpha], lr=cfg.lr, fused=fused)
        self.sample_gen = torch.Generator(device=self.device).manual_seed(self.seed + 1)
        self.num_updates = 0
        self.last_metrics: dict[str, float] = {}
        """The latest :meth:`update`'s metrics (empty before the first one of this process)."""

    # -- acting -------------------------------------------------------------------------------
    @property
    def alpha(self) -> float:
        return float(self.log_alpha.exp())

    def predict(self, obs: npt.ArrayLike, deterministic: bool = False) -> int | npt.NDArray[np.int64]:  # noqa: FBT001, FBT002
        """Action for one observation (obs_dim,) -> int, or a batch (B, obs_dim) -> (B,) int64."""
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        if x.shape[-1] != self.obs_dim or x.ndim not in (1, 2):
            msg = f"obs must have shape ({self.obs_dim},) or (B, {self.obs_dim}), got {x.shape}"
            raise ConfigError(msg)
        with torch.inference_mode():
            logits = self.actor(torch.from_numpy(x.reshape(-1, self.obs_dim)).to(self.device))[0]
            if deterministic:
                a = logits.argmax(-1)
            else:
                a = torch.multinomial(torch.softmax(logits, -1), 1, generator=self.sample_gen).squeeze(-1)
        out = a.cpu().numpy().astype(np.int64)
        return int(out[0]) if single else out

    # -- learning -----------------------------------------------------------------------------
    def update(self, batch: Batch) -> dict[str, float]:
        """One gradient step on critics, actor and temperature; returns CleanRL-style ``losses/*`` metrics.

        Gradients are computed in closed form (the networks are plain ReLU MLPs, see
        :class:`StackedMLP`); ``test_sac_discrete`` checks them against :meth:`update_autograd`.
        """
        obs, action, reward, discount, next_obs = batch
        n = obs.shape[0]
        with torch.no_grad():
            alpha = self.log_alpha.exp()

            # critic step: y = r + d · Σ_a π(a|s') (min_i Q̄_i(s', a) − α log π(a|s'))
            # one actor pass over [obs; next_obs]: the obs half is reused by the actor step below
            logits, a_inputs = self.actor.forward_train(torch.cat([obs, next_obs]))
            logp_both = torch.log_softmax(logits[0], dim=-1)
            probs_both = logp_both.exp()
            next_logp, logp = logp_both[n:], logp_both[:n]
            q_next = self.critic_target.forward_train(next_obs)[0].amin(0)
            v_next = (probs_both[n:] * (q_next - alpha * next_logp)).sum(-1)
            y = reward + discount * v_next
            q, q_inputs = self.critic.forward_train(obs)  # (2, B, A)
            index = action.view(1, -1, 1).expand(2, -1, 1)
            q_taken = q.gather(2, index).squeeze(-1)  # (2, B)
            td = q_taken - y
            qf_losses = td.square().mean(1)  # (2,); qf_loss = qf1_loss + qf2_loss
            grad_q = torch.zeros_like(q).scatter_(2, index, (td * (2.0 / n)).unsqueeze(-1))
            self.critic.backward(grad_q, q_inputs)

            # actor step: L = E_s Σ_a π(a|s) (α log π(a|s) − min_i Q_i(s, a)) with c = α log π − Q,
            # dL/dlogits = π ⊙ (c − Σ_a π c) / B (the α-term's own gradient sums to zero).
            probs = probs_both[:n]
            c = alpha * logp - q.amin(0)
            per_state = (probs * c).sum(-1, keepdim=True)
            actor_loss = per_state.mean()
            self.actor.backward((probs * (c - per_state) * (1.0 / n)).unsqueeze(0), a_inputs)

            # temperature step: J(log α) = α (H(π) − H̄), so dJ/dlog α = α (H − H̄)
            entropy = -(probs * logp).sum(-1).mean()
            alpha_loss = alpha * (entropy - self.target_entropy)
            if self.config.autotune:
                self.log_alpha.grad = alpha_loss.reshape(())
            self._step()
            self.last_metrics = _metrics(qf_losses[0], qf_losses[1], actor_loss, alpha, alpha_loss, entropy, q_taken)
            return self.last_metrics

    def update_autograd(self, batch: Batch) -> dict[str, float]:
        """:meth:`update` with the same losses written plainly and differentiated by autograd, CleanRL style.

        Slower; the definition that the closed-form gradients of :meth:`update` are tested against
        (``test_sac_discrete``), and the place to change a loss first. Always float32 matmuls.
        """
        obs, action, reward, discount, next_obs = batch
        actor_flat = self.actor.flat.detach().requires_grad_()
        critic_flat = self.critic.flat.detach().requires_grad_()
        log_alpha = self.log_alpha.detach().requires_grad_()
        alpha = log_alpha.detach().exp()

        # critic loss: MSE of each Q_i(s, a) to y = r + d · Σ_a π(a|s') (min_i Q̄_i(s', a) − α log π(a|s'))
        with torch.no_grad():
            next_logp = torch.log_softmax(self.actor.forward_with(actor_flat, next_obs)[0], -1)
            q_next = self.critic_target.forward_with(self.critic_target.flat, next_obs).amin(0)
            y = reward + discount * (next_logp.exp() * (q_next - alpha * next_logp)).sum(-1)
        q = self.critic.forward_with(critic_flat, obs)  # (2, B, A)
        q_taken = q.gather(2, action.view(1, -1, 1).expand(2, -1, 1)).squeeze(-1)  # (2, B)
        qf1_loss, qf2_loss = F.mse_loss(q_taken[0], y), F.mse_loss(q_taken[1], y)

        # actor loss: E_s Σ_a π(a|s) (α log π(a|s) − min_i Q_i(s, a)), with the Q(s, ·) of the critic pass
        logp = torch.log_softmax(self.actor.forward_with(actor_flat, obs)[0], -1)
        probs = logp.exp()
        actor_loss = (probs * (alpha * logp - q.detach().amin(0))).sum(-1).mean()

        # temperature loss: α (H(π) − H̄), minimised in log α
        entropy = -(probs * logp).sum(-1).mean().detach()
        alpha_loss = log_alpha.exp() * (entropy - self.target_entropy)

        (critic_grad,) = torch.autograd.grad(qf1_loss + qf2_loss, critic_flat)
        (actor_grad,) = torch.autograd.grad(actor_loss, actor_flat)
        with torch.no_grad():
            assert self.critic.flat.grad is not None and self.actor.flat.grad is not None  # noqa: S101 - set in __init__
            self.critic.flat.grad.copy_(critic_grad)
            self.actor.flat.grad.copy_(actor_grad)
            if self.config.autotune:
                self.log_alpha.grad = torch.autograd.grad(alpha_loss, log_alpha)[0]
            self._step()
            return _metrics(qf1_loss, qf2_loss, actor_loss, alpha, alpha_loss.detach(), entropy, q_taken.detach())

    def _step(self) -> None:
        """Adam on the gradients an update wrote, then the target critics' Polyak step.

        The actor's gradient used Q(s, ·) and α from before this step, so stepping the critics,
        the actor and α together is the same as stepping them one after another.
        """
        self.optimizer.step()
        self.num_updates += 1
        if self.num_updates % self.config.target_update_interval == 0:
            self.critic_target.flat.lerp_(self.critic.flat, self.config.tau)

    def learn(self, buffer: ReplayBuffer, num_updates: int) -> Self:
        """Run ``num_updates`` updates on batches drawn from ``buffer`` (SB3-style, returns self)."""
        for _ in range(num_updates):
            self.update(buffer.sample(self.config.batch_size))
        return self

    # -- weights for the policy -------------------------------------------------------------
    def policy_weights(self) -> bytes:
        """Actor weights as an ``.npz`` blob (no pickle) for :meth:`SkillPolicy.from_weights`.

        Holds ``format`` (:data:`WEIGHTS_FORMAT`), ``obs_dim``, ``n_actions``, ``version``
        (= ``num_updates``, increasing over training) and ``w{i}``/``b{i}`` per layer, and ends in
        the sha256 of all that (:func:`sas_ros.integrity.seal`).
        """
        arrays: dict[str, npt.NDArray[Any]] = {
            "format": np.array(WEIGHTS_FORMAT, dtype=np.int64),
            "obs_dim": np.array(self.obs_dim, dtype=np.int64),
            "n_actions": np.array(self.n_actions, dtype=np.int64),
            "version": np.array(self.num_updates, dtype=np.int64),
        }
        with torch.no_grad():
            for i, (w, b) in enumerate(self.actor.layers()):
                arrays[f"w{i}"] = w[0].cpu().numpy().astype(np.float32)
                arrays[f"b{i}"] = b[0, 0].cpu().numpy().astype(np.float32)
        out = io.BytesIO()
        np.savez(out, **arrays)  # type: ignore[arg-type]
        return seal(out.getvalue())

    # -- checkpoints ------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume: weights, optimisers, temperature, counters, RNG state."""
        return {
            "format": CHECKPOINT_FORMAT,
            "obs_dim": self.obs_dim,
            "n_actions": self.n_actions,
            "seed": self.seed,
            "config": self.config.to_dict(),
            "num_updates": self.num_updates,
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "log_alpha": self.log_alpha.detach().cpu(),
            "optimizer": self.optimizer.state_dict(),
            "sample_gen": self.sample_gen.get_state(),
        }

    def save(self, path: str | os.PathLike[str], replay: ReplayBuffer | None = None, *,
             extra: dict[str, Any] | None = None) -> None:
        """Write a checkpoint (``torch.save`` of tensors and plain values only, then the sha256 of
        those bytes) atomically, and the policy's weights beside it (:func:`policy_weights_path`),
        the file a policy node runs from.

        Args:
            path: file to write.
            replay: also store this replay buffer (resuming training needs it).
            extra: plain values (numbers, strings, lists, dicts) stored alongside, e.g. trainer state.
        """
        state = {"agent": self.state_dict(), "replay": replay.state_dict() if replay is not None else None,
                 "extra": extra or {}}
        path = Path(path)
        with atomic_path(path) as tmp:
            torch.save(state, tmp)
            seal_file(tmp)
        atomic_write(policy_weights_path(path), self.policy_weights())

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, device: str | None = None) -> tuple[SacDiscrete, ReplayBuffer | None]:
        """Read a checkpoint written by :meth:`save` (a new agent; not in place).

        Loading uses ``torch.load(weights_only=True)``: no arbitrary pickle is executed, and only
        once the file's sha256 matches the one it ends in.

        Returns:
            ``(agent, replay)`` where replay is None if the checkpoint holds none.

        Raises:
            CheckpointError: the file is missing, damaged (checksum), not a checkpoint, of another
                format, or inconsistent.
        """
        agent, replay, _ = cls.load_with_extra(path, device=device)
        return agent, replay

    @classmethod
    def load_with_extra(cls, path: str | os.PathLike[str], *, device: str | None = None,
                        ) -> tuple[SacDiscrete, ReplayBuffer | None, dict[str, Any]]:
        """:meth:`load` that also returns the ``extra`` values given to :meth:`save`."""
        path = Path(path)
        try:
            sealed = file_seal_status(path)
        except FileNotFoundError:
            msg = f"checkpoint {path} does not exist"
            raise CheckpointError(msg) from None
        except OSError as err:
            msg = f"cannot read checkpoint {path}: {err}"
            raise CheckpointError(msg) from None
        if sealed == MISMATCH:
            msg = (f"{path} is damaged: its content no longer matches the sha256 it carries "
                   "(changed or corrupted since); not loaded")
            raise CheckpointError(msg)
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as err:  # torch/pickle/zip raise many kinds for corrupt files
            msg = f"{path} is not a readable sas_ros checkpoint (damaged, or not written by sas_ros): {_load_failure(err)}"
            raise CheckpointError(msg) from err
        try:
            a = state["agent"]
            if a["format"] not in CHECKPOINT_FORMATS_READ:
                msg = f"{path}: checkpoint format {a['format']!r}, expected one of {list(CHECKPOINT_FORMATS_READ)}"
                raise CheckpointError(msg)
            if sealed != OK:
                if a["format"] not in UNSEALED_CHECKPOINT_FORMATS:
                    msg = f"{path} is damaged: the sha256 it ends in is missing or unreadable (cut short?); not loaded"
                    raise CheckpointError(msg)
                log.warning("%s: a %s checkpoint, written before checkpoints carried a checksum: loaded unchecked",
                            path, a["format"])
            cfg_values = dict(a["config"])
            if device is not None:
                cfg_values["device"] = device
            cfg = SacConfig.from_dict(cfg_values)
            agent = cls(int(a["obs_dim"]), int(a["n_actions"]), cfg, seed=int(a["seed"]))
            agent.actor.load_state_dict(a["actor"])
            agent.critic.load_state_dict(a["critic"])
            agent.critic_target.load_state_dict(a["critic_target"])
            with torch.no_grad():
                agent.log_alpha.copy_(a["log_alpha"])
            agent.optimizer.load_state_dict(a["optimizer"] if "optimizer" in a else _merged_v1_optimizers(a))
            if agent.device.type == "cpu":
                agent.sample_gen.set_state(a["sample_gen"])
            agent.num_updates = int(a["num_updates"])
            replay = None
            if state.get("replay") is not None:
                replay = ReplayBuffer.from_state_dict(state["replay"], device=agent.device)
                if replay.obs_dim != agent.obs_dim:
                    msg = f"{path}: replay obs_dim {replay.obs_dim} != agent obs_dim {agent.obs_dim}"
                    raise CheckpointError(msg)
            extra = dict(state.get("extra") or {})
        except CheckpointError:
            raise
        except (KeyError, TypeError, ValueError, RuntimeError, AttributeError) as err:
            msg = f"{path}: malformed checkpoint: {err!r}"
            raise CheckpointError(msg) from err
        return agent, replay, extra


def _merged_v1_optimizers(agent_state: dict[str, Any]) -> dict[str, Any]:
    """A v1 checkpoint's three Adam states (actor, critic, temperature: one parameter each) as the
    state of the one optimizer over (actor, critic, log α) that v2 keeps."""
    parts = [agent_state["actor_opt"], agent_state["critic_opt"], agent_state["alpha_opt"]]
    group = {**parts[0]["param_groups"][0], "params": [0, 1, 2]}
    state = {i: part["state"][0] for i, part in enumerate(parts) if 0 in part["state"]}
    return {"state": state, "param_groups": [group]}


_METRIC_KEYS = (
    "losses/qf1_loss",
    "losses/qf2_loss",
    "losses/qf_loss",
    "losses/actor_loss",
    "losses/alpha",
    "losses/alpha_loss",
    "losses/entropy",
    "losses/qf1_values",
    "losses/qf2_values",
)


def _metrics(qf1_loss: torch.Tensor, qf2_loss: torch.Tensor, actor_loss: torch.Tensor, alpha: torch.Tensor,
             alpha_loss: torch.Tensor, entropy: torch.Tensor, q_taken: torch.Tensor) -> dict[str, float]:
    """An update's ``losses/*`` metrics, read back from the device in one transfer."""
    values = torch.stack(
        [qf1_loss, qf2_loss, qf1_loss + qf2_loss, actor_loss, alpha, alpha_loss, entropy,
         q_taken[0].mean(), q_taken[1].mean()],
    ).cpu().tolist()
    return dict(zip(_METRIC_KEYS, values))
