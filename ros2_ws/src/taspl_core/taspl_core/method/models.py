"""The two learned models: the task-space policy pi_o and the forward dynamics model f.

Both are small tanh MLPs with fixed input/output scaling, trained by Adam on
mean squared error. Each also offers a NumPy forward pass over the *same*
parameter memory (views, no copies), because one decision of the IIDM must
take tens of microseconds and a PyTorch call alone costs about that.

The FDM predicts the change of the state, s' = s + delta_scale * net(...):
a step of these simulators moves the state by a few percent of its range, so
predicting s' directly makes the network learn the identity and drowns the
action's effect in its error; predicting the scaled change puts the action's
effect at unit size. (Measured: see docs/library.md.)
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn


def mlp(in_dim: int, hidden: Sequence[int], out_dim: int) -> nn.Sequential:
    """Linear-tanh stack with a linear head."""
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_dim, width), nn.Tanh()]
        in_dim = width
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class NumpyMLP:
    """A float32 NumPy view of an MLP's weights, given in torch's (out, in) layout, or stacked
    (K, out, in) for K networks evaluated together; stays current as the optimiser updates
    them in place."""

    def __init__(self, weights: Sequence[torch.Tensor], biases: Sequence[torch.Tensor]):
        self.stacked = weights[0].dim() == 3
        self.weights = [np.swapaxes(w.detach().numpy(), -1, -2) for w in weights]
        self.biases = [
            b.detach().numpy()[:, None] if self.stacked else b.detach().numpy() for b in biases
        ]

    @classmethod
    def of(cls, net: nn.Sequential) -> NumpyMLP:
        linears = [m for m in net if isinstance(m, nn.Linear)]
        return cls([m.weight for m in linears], [m.bias for m in linears])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            x = np.tanh(x @ w + b)
        return x @ self.weights[-1] + self.biases[-1]


class NumpyFdm:
    """f's NumPy forward pass, s' = s + delta_scale * net([s / state_scale, enc]), over the
    live weights of one forward model (or, stacked, of an ensemble's members at once)."""

    def __init__(
        self, mlp: NumpyMLP, state_dim: int, state_scale: torch.Tensor, delta_scale: torch.Tensor
    ):
        self.mlp, self.state_dim = mlp, state_dim
        self.scale, self.delta = state_scale.numpy(), delta_scale.numpy()

    def candidates(self, s: np.ndarray, enc: np.ndarray) -> np.ndarray:
        """Next states of `s` (one state, or one per row of `enc`; stacked: one such per
        member) under each encoded action, (K,) num_rows x state_dim."""
        weights, biases, d = self.mlp.weights, self.mlp.biases, self.state_dim
        w0 = weights[0]
        s32 = np.asarray(s, dtype=np.float32) / self.scale
        x = s32 @ w0[..., :d, :]
        if self.mlp.stacked and s32.ndim == 1:  # one state for every member
            x = x[:, None]
        x = np.tanh(x + enc @ w0[..., d:, :] + biases[0])
        for w, b in zip(weights[1:-1], biases[1:-1], strict=True):
            x = np.tanh(x @ w + b)
        return s + self.delta * (x @ weights[-1] + biases[-1])


class _NumpyMirrored(nn.Module, abc.ABC):
    """A module whose NumPy forward pass reads the live parameters.

    The views are rebuilt after a copy (`copy.deepcopy` restores state through
    `__setstate__`), so a copied model never acts with its original's weights.
    """

    @abc.abstractmethod
    def _bind_numpy(self) -> None:
        """Build the NumPy views of the parameters (each model knows its own)."""

    def __setstate__(self, state: dict) -> None:
        super().__setstate__(state)
        self._bind_numpy()


def _as_param(values: Sequence[float]) -> torch.Tensor:
    return torch.as_tensor(np.asarray(values, dtype=np.float32))


class TaskPolicy(_NumpyMirrored):
    """pi_o: observation -> next desired observation, o_des = o + e_o * net(o / obs_scale).

    Written as a step of e_o so that the correction target of a step,
    o + h * e_o, is simply h for the network, and the untrained policy asks to
    stay where it is.
    """

    def __init__(
        self, obs_dim: int, hidden: Sequence[int], obs_scale: Sequence[float], e_o: Sequence[float]
    ):
        super().__init__()
        self.obs_dim = obs_dim
        self.hidden = tuple(hidden)
        self.net = mlp(obs_dim, hidden, obs_dim)
        self.register_buffer("obs_scale", _as_param(obs_scale))
        self.register_buffer("e_o", _as_param(e_o))
        self._bind_numpy()

    def _bind_numpy(self) -> None:
        self._np = NumpyMLP.of(self.net)
        self._scale_np = self.obs_scale.numpy()
        self._e_np = self.e_o.numpy()

    def forward(self, o: torch.Tensor) -> torch.Tensor:
        return o + self.e_o * self.net(o / self.obs_scale)

    def predict(self, o: np.ndarray) -> np.ndarray:
        """NumPy o_des for one observation (or a batch)."""
        o32 = np.asarray(o, dtype=np.float32)
        return o + self._e_np * self._np(o32 / self._scale_np)


class ForwardModel(_NumpyMirrored):
    """f(s, a) = s + delta_scale * net([s / state_scale, enc(a)]).

    `num_actions` > 0: a discrete action set, encoded one-hot.
    `num_actions` == 0: a continuous action of `action_dim` values, fed as is.
    """

    def __init__(
        self,
        state_dim: int,
        num_actions: int,
        hidden: Sequence[int],
        state_scale: Sequence[float],
        delta_scale: Sequence[float],
        action_dim: int = 0,
    ):
        super().__init__()
        if (num_actions > 0) == (action_dim > 0):
            raise ValueError("give either num_actions (discrete) or action_dim (continuous)")
        self.state_dim = state_dim
        self.num_actions = num_actions
        self.action_dim = action_dim
        self.hidden = tuple(hidden)
        self.enc_dim = num_actions or action_dim
        self.net = mlp(state_dim + self.enc_dim, hidden, state_dim)
        self.register_buffer("state_scale", _as_param(state_scale))
        self.register_buffer("delta_scale", _as_param(delta_scale))
        self._eye = np.eye(max(num_actions, 1), dtype=np.float32)
        self._bind_numpy()

    def _bind_numpy(self) -> None:
        self._np = NumpyFdm(
            NumpyMLP.of(self.net), self.state_dim, self.state_scale, self.delta_scale
        )

    def encode(self, a: torch.Tensor) -> torch.Tensor:
        if self.num_actions:
            return nn.functional.one_hot(a.long(), self.num_actions).float()
        return a.float().reshape(-1, self.action_dim)

    def forward(self, s: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        x = torch.cat([s / self.state_scale, self.encode(a)], dim=-1)
        return s + self.delta_scale * self.net(x)

    def predict_candidates(self, s: np.ndarray, enc: np.ndarray) -> np.ndarray:
        """Next states under each encoded candidate action (rows of `enc`), from one state
        `s` or from one state per row."""
        return self._np.candidates(s, enc)

    def predict_all(self, s: np.ndarray) -> np.ndarray:
        """(num_actions, state_dim): the next state under every discrete action."""
        return self._np.candidates(s, self._eye)


class FdmEnsemble(_NumpyMirrored):
    """K forward models of one shape, trained on batches of their own: where they agree f
    knows the outcome, where they spread (off the data) it does not.

    The members' weights are stacked, (K, out, in) a layer, so one batched pass of torch
    trains all K (a quarter of the time of K passes; each member's arithmetic is as its own
    `ForwardModel`'s). `forward(s, a)` and `predict_all(s)` return one prediction per
    member, stacked first; given states stacked per member, (K, ..., state_dim), member k
    predicts from s[k] (how the IIDM's look-ahead follows each member's own path).
    """

    def __init__(self, members: Sequence[ForwardModel]):
        """Stack `members`' weights (copies); they are drawn as K separate models, so an
        ensemble starts as its members would on their own."""
        super().__init__()
        if len(members) < 2:
            raise ValueError("an ensemble has at least two members")
        first = members[0]
        self.state_dim, self.num_actions = first.state_dim, first.num_actions
        self.action_dim, self.hidden = first.action_dim, first.hidden
        self.num_members = len(members)
        layers = [[m for m in member.net if isinstance(m, nn.Linear)] for member in members]
        self.weights = nn.ParameterList(
            torch.stack([linears[i].weight.detach() for linears in layers])
            for i in range(len(layers[0]))
        )
        self.biases = nn.ParameterList(
            torch.stack([linears[i].bias.detach() for linears in layers])
            for i in range(len(layers[0]))
        )
        self.register_buffer("state_scale", first.state_scale.clone())
        self.register_buffer("delta_scale", first.delta_scale.clone())
        self._eye = first._eye
        self.register_load_state_dict_pre_hook(_stack_member_keys)
        self._bind_numpy()

    def _bind_numpy(self) -> None:
        mlp = NumpyMLP(list(self.weights), list(self.biases))
        self._np = NumpyFdm(mlp, self.state_dim, self.state_scale, self.delta_scale)

    def forward(self, s: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """Each member's next state: (K, d) for one state, (K, B, d) for a batch shared by
        the members or for a (K, B, d) batch of each member's own."""
        if s.dim() == 1:
            return self.forward(s.unsqueeze(0), a.unsqueeze(0))[:, 0]
        enc = (
            nn.functional.one_hot(a.long(), self.num_actions).float()
            if self.num_actions
            else a.float().reshape(*s.shape[:-1], self.action_dim)
        )
        x = torch.cat([s / self.state_scale, enc], dim=-1)
        if s.dim() == 2:  # one batch for every member
            x = x.expand(self.num_members, *x.shape)
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            x = torch.tanh(_StackedLinear.apply(x, w, b))
        return s + self.delta_scale * _StackedLinear.apply(x, self.weights[-1], self.biases[-1])

    def predict_all(self, s: np.ndarray) -> np.ndarray:
        """(K, num_actions, state_dim): each member's next state under every action."""
        return self._np.candidates(s, self._eye)

    def predict_candidates(self, s: np.ndarray, enc: np.ndarray) -> np.ndarray:
        """(K, rows, state_dim): each member's next state under each candidate action (rows of
        `enc`), from one state or from the member's own state per row, (K, rows, state_dim)."""
        return self._np.candidates(s, enc)


class _StackedLinear(torch.autograd.Function):
    """y[k] = x[k] @ w[k].T + b[k], K layers in one batched product. The backward takes each
    gradient in nn.Linear's order (dW = g.T @ x, dx = g @ W), so every member learns bit for
    bit as a `ForwardModel` of its own would (bmm's own backward sums dW the other way)."""

    @staticmethod
    def forward(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(b.unsqueeze(1), x, w.transpose(1, 2))

    @staticmethod
    def setup_context(ctx: Any, inputs: tuple[torch.Tensor, ...], output: torch.Tensor) -> None:
        x, w, _ = inputs
        ctx.save_for_backward(x, w)

    @staticmethod
    def backward(ctx: Any, g: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        x, w = ctx.saved_tensors
        dx = torch.bmm(g, w) if ctx.needs_input_grad[0] else None
        return dx, torch.bmm(g.transpose(1, 2), x), g.sum(1)


def _stack_member_keys(module: FdmEnsemble, state: dict, prefix: str, *_: object) -> None:
    """Read an ensemble saved as K member models (`members.k.net.j.weight`, the layout of
    checkpoints before the weights were stacked) into the stacked layout."""
    old = f"{prefix}members.0.net.0.weight"
    if old not in state:
        return
    for i in range(len(module.weights)):
        for kind, target in (("weight", "weights"), ("bias", "biases")):
            keys = [f"{prefix}members.{k}.net.{2 * i}.{kind}" for k in range(module.num_members)]
            if not all(key in state for key in keys):
                return  # load_state_dict reports what is missing
            state[f"{prefix}{target}.{i}"] = torch.stack([state.pop(key) for key in keys])
    for k in range(module.num_members):  # each member's copy of the ensemble's scales
        for name in ("state_scale", "delta_scale"):
            state.pop(f"{prefix}members.{k}.{name}", None)


FDM = ForwardModel | FdmEnsemble
"""f: one forward model, or an ensemble of them (AgentConfig.fdm_ensemble)."""


class StateActionPolicy(_NumpyMirrored):
    """pi_s of TIPS / BCO: state -> logits over the discrete actions."""

    def __init__(
        self, state_dim: int, num_actions: int, hidden: Sequence[int], state_scale: Sequence[float]
    ):
        super().__init__()
        self.state_dim = state_dim
        self.num_actions = num_actions
        self.hidden = tuple(hidden)
        self.net = mlp(state_dim, hidden, num_actions)
        self.register_buffer("state_scale", _as_param(state_scale))
        self._bind_numpy()

    def _bind_numpy(self) -> None:
        self._np = NumpyMLP.of(self.net)
        self._scale_np = self.state_scale.numpy()

    def forward(self, s: torch.Tensor) -> torch.Tensor:
        return self.net(s / self.state_scale)

    def act(self, s: np.ndarray) -> int:
        return int(np.argmax(self._np(np.asarray(s, dtype=np.float32) / self._scale_np)))


class Trainer:
    """Adam on one model; one call = one gradient step.

    torch.optim.Adam(foreach=False) written out, the same floats in the same order (a test
    holds them equal bit for bit): every torch.optim optimizer imports torch._dynamo on
    first use, about 2 s of the start of each process that learns (the learner node, every
    bench worker) for a compiler nothing here runs. The per-tensor loop is what suits
    networks this small.
    """

    BETAS = (0.9, 0.999)
    EPS = 1e-8

    def __init__(self, model: nn.Module, lr: float):
        self.lr = lr
        self.params = [p for p in model.parameters() if p.requires_grad]
        self.moments = [(torch.zeros_like(p), torch.zeros_like(p)) for p in self.params]
        self.steps = [0.0] * len(self.params)
        """Adam's step count per tensor: a tensor without a gradient is not stepped."""

    def step(self, loss: torch.Tensor) -> float:
        for p in self.params:
            p.grad = None
        loss.backward()
        beta1, beta2 = self.BETAS
        with torch.no_grad():
            for i, (p, (mean, sq_mean)) in enumerate(zip(self.params, self.moments, strict=True)):
                if p.grad is None:
                    continue
                self.steps[i] += 1.0
                t = self.steps[i]
                mean.lerp_(p.grad, 1 - beta1)
                sq_mean.mul_(beta2).addcmul_(p.grad, p.grad, value=1 - beta2)
                denom = (sq_mean.sqrt() / (1 - beta2**t) ** 0.5).add_(self.EPS)
                p.addcdiv_(mean, denom, value=-(self.lr / (1 - beta1**t)))
        return float(loss.detach())


def float_tensor(x: np.ndarray) -> torch.Tensor:
    """float32, the dtype of every model here (NumPy states are float64)."""
    return torch.as_tensor(np.asarray(x, dtype=np.float32))


def policy_loss(policy: TaskPolicy, o: np.ndarray, o_target: np.ndarray) -> torch.Tensor:
    """MSE in units of e_o, so every observed dim counts the same."""
    return (((policy(float_tensor(o)) - float_tensor(o_target)) / policy.e_o) ** 2).mean()


def fdm_loss(fdm: FDM, s: np.ndarray, a: np.ndarray, s_next: np.ndarray) -> torch.Tensor:
    """MSE of the predicted change, in units of delta_scale (an ensemble: over its members,
    each on its own batch when s, a, s' are stacked per member)."""
    a_t = torch.as_tensor(a)
    return (((fdm(float_tensor(s), a_t) - float_tensor(s_next)) / fdm.delta_scale) ** 2).mean()


def action_loss(policy: StateActionPolicy, s: np.ndarray, a: np.ndarray) -> torch.Tensor:
    return nn.functional.cross_entropy(policy(float_tensor(s)), torch.as_tensor(a).long())
