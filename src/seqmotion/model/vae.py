"""Temporal VAE over snippet codes (paper §3.1 and Fig. 3; T2M's prior / posterior / generator).

At each 4-frame step t, with gate code g^t (Eq. 4), fused text feature F_sem^t (Eq. 2) and
target code c^t (training only):

    prior:      (μ_p, log σ²_p) = GRU_p([g^t, F_sem^t] + PE[tta])
    posterior:  (μ_q, log σ²_q) = GRU_q([g^t, c^t, F_sem^t] + PE[tta])
    z = μ + ε·σ  (posterior in training, prior at inference)
    generator:  ĉ^t = MLP(GRU_g([g^t, F_sem^t, z] + PE[tta]))

Each input is embedded (Linear -> LayerNorm -> LeakyReLU) before the positional term is added.
The three GRUs start from hidden states computed from the global text feature (h^0 from G_pre,
§3.2). ``tta`` ("time to arrival") is the number of snippets still to generate, including the
current one: it tells the model where the segment ends.

Official quirks: the ST2M code uses ``tta = 49 - t`` (independent of the segment's length) where
T2M uses the remaining length; we use the remaining length too, so the model knows when to
finish (``ModelConfig.time_to_arrival = "official"`` restores ST2M's rule for its released
checkpoints). T2M's prior / posterior feed the same embedded input to every stacked GRU layer;
ours stack properly (layer l reads layer l-1's output); with the default single layer the two
agree. μ and log σ² come from one Linear (split in two) instead of two; the function is the same.
"""

from __future__ import annotations

import dataclasses

import torch
from torch import nn

from seqmotion.model.config import ModelConfig
from seqmotion.model.layers import sinusoidal_table, xavier_init_

Hidden = tuple[torch.Tensor, ...]  # one (B, H) tensor per GRU layer


def _embedding(input_dim: int, hidden_dim: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(input_dim, hidden_dim), nn.LayerNorm(hidden_dim), nn.LeakyReLU(0.2))


class _RecurrentCore(nn.Module):
    """Embed -> + PE -> stacked GRU cells; the hidden state starts from a projection of G."""

    def __init__(self, input_dim: int, hidden_dim: int, num_layers: int, init_dim: int) -> None:
        super().__init__()
        self.hidden_dim = hidden_dim
        self.num_layers = num_layers
        self.embed = _embedding(input_dim, hidden_dim)
        self.cells = nn.ModuleList(nn.GRUCell(hidden_dim, hidden_dim) for _ in range(num_layers))
        self.init_proj = nn.Linear(init_dim, hidden_dim * num_layers)

    def initial_hidden(self, global_feature: torch.Tensor) -> Hidden:
        """h^0 of every layer from the global text feature (B, init_dim)."""
        return tuple(self.init_proj(global_feature).split(self.hidden_dim, dim=-1))

    def run(self, x: torch.Tensor, hidden: Hidden, position: torch.Tensor) -> Hidden:
        h_in = self.embed(x) + position
        new_hidden = []
        for cell, h in zip(self.cells, hidden, strict=True):
            h_in = cell(h_in, h)
            new_hidden.append(h_in)
        return tuple(new_hidden)


class GaussianCell(_RecurrentCore):
    """Prior or posterior network: one step gives (μ, log σ²) of the latent (T2M's ``TextDecoder``)."""

    def __init__(self, input_dim: int, hidden_dim: int, latent_dim: int, num_layers: int, init_dim: int) -> None:
        super().__init__(input_dim, hidden_dim, num_layers, init_dim)
        self.head = nn.Linear(hidden_dim, 2 * latent_dim)
        xavier_init_(self.embed)
        xavier_init_(self.init_proj)
        xavier_init_(self.head)

    def forward(self, x: torch.Tensor, hidden: Hidden, position: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor, Hidden]:
        """One step: ``x`` (B, input_dim), ``position`` (B, H) -> μ, log σ² (B, z) and the new hidden."""
        hidden = self.run(x, hidden, position)
        mu, logvar = self.head(hidden[-1]).chunk(2, dim=-1)
        return mu, logvar, hidden


class CodeGeneratorCell(_RecurrentCore):
    """The generator network: one step gives the next snippet code (T2M's ``TextVAEDecoder``)."""

    def __init__(self, input_dim: int, hidden_dim: int, code_dim: int, num_layers: int, init_dim: int) -> None:
        super().__init__(input_dim, hidden_dim, num_layers, init_dim)
        self.output = nn.Sequential(
            nn.Linear(hidden_dim, hidden_dim), nn.LayerNorm(hidden_dim), nn.LeakyReLU(0.2),
            nn.Linear(hidden_dim, code_dim),
        )
        xavier_init_(self.embed)
        xavier_init_(self.init_proj)
        xavier_init_(self.output)

    def forward(self, x: torch.Tensor, hidden: Hidden, position: torch.Tensor) -> tuple[torch.Tensor, Hidden]:
        """One step: ``x`` (B, input_dim) -> code ĉ^t (B, C) and the new hidden."""
        hidden = self.run(x, hidden, position)
        return self.output(hidden[-1]), hidden


def reparameterize(mu: torch.Tensor, logvar: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
    """z = μ + ε·exp(½ log σ²), with the caller's ε (so sampling can be seeded and pre-drawn)."""
    return mu + noise * torch.exp(0.5 * logvar)


@dataclasses.dataclass(frozen=True)
class VAEState:
    """Hidden states of the three networks between steps (posterior is None at inference)."""

    prior: Hidden
    generator: Hidden
    posterior: Hidden | None = None

    @property
    def query(self) -> torch.Tensor:
        """The generator's last-layer hidden h^t, the next attention query (Eq. 2)."""
        return self.generator[-1]


@dataclasses.dataclass(frozen=True)
class TrainStep:
    code: torch.Tensor
    mu_posterior: torch.Tensor
    logvar_posterior: torch.Tensor
    mu_prior: torch.Tensor
    logvar_prior: torch.Tensor
    state: VAEState


class TemporalVAE(nn.Module):
    """Prior, posterior and generator recurrent networks plus the tta position table."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        c, a, z, h = config.code_dim, config.att_dim, config.latent_dim, config.hidden_dim
        layers = config.num_gru_layers
        self.latent_dim = z
        self.prior = GaussianCell(c + a, h, z, layers, h)
        self.posterior = GaussianCell(c + c + a, h, z, layers, h)
        self.generator = CodeGeneratorCell(c + a + z, h, c, layers, h)
        self.register_buffer("position_table", sinusoidal_table(config.max_positions, h), persistent=False)
        self.time_to_arrival = config.time_to_arrival
        self.max_snippets = config.max_snippets

    def positional_terms(self, num_snippets: torch.Tensor, num_steps: int) -> torch.Tensor:
        """PE[tta] for every step: (num_steps, B, H), tta = num_snippets - t (0 past the end).

        With ``time_to_arrival == "official"``, tta = max_snippets - t for every sample (ST2M).
        """
        steps = torch.arange(num_steps, device=num_snippets.device).unsqueeze(1)
        if self.time_to_arrival == "official":
            num_snippets = torch.full_like(num_snippets, self.max_snippets)
        tta = (num_snippets.unsqueeze(0) - steps).clamp(0, self.position_table.shape[0] - 1)
        return self.position_table[tta]

    def initial_state(self, global_feature: torch.Tensor, with_posterior: bool) -> VAEState:
        """Hidden states h^0 of the networks, all from the global text feature (B, H)."""
        return VAEState(
            prior=self.prior.initial_hidden(global_feature),
            generator=self.generator.initial_hidden(global_feature),
            posterior=self.posterior.initial_hidden(global_feature) if with_posterior else None,
        )

    def train_step(self, gate: torch.Tensor, target: torch.Tensor, fused: torch.Tensor, state: VAEState,
                   position: torch.Tensor, noise: torch.Tensor, use_prior: bool = False,
                   prior_mean_only: bool = False) -> TrainStep:
        """One teacher-side step: posterior and prior statistics, and the code from posterior z.

        ``use_prior`` decodes from the prior's z instead (our validation pass); ``noise``
        is ε for whichever distribution is sampled. ``prior_mean_only`` (with ``use_prior``) keeps
        the losses of this step off the prior's variance (``prior_path_scope="prior_mean"``; the
        caller freezes the decoders).
        """
        if state.posterior is None:
            raise ValueError("train_step needs a state made with with_posterior=True")
        mu_q, logvar_q, h_q = self.posterior(torch.cat([gate, target, fused], dim=-1), state.posterior, position)
        mu_p, logvar_p, h_p = self.prior(torch.cat([gate, fused], dim=-1), state.prior, position)
        if use_prior:
            z = reparameterize(mu_p, logvar_p.detach() if prior_mean_only else logvar_p, noise)
        else:
            z = reparameterize(mu_q, logvar_q, noise)
        code, h_g = self.generator(torch.cat([gate, fused, z], dim=-1), state.generator, position)
        return TrainStep(code, mu_q, logvar_q, mu_p, logvar_p, VAEState(prior=h_p, generator=h_g, posterior=h_q))

    def sample_step(self, gate: torch.Tensor, fused: torch.Tensor, prior_hidden: Hidden, generator_hidden: Hidden,
                    position: torch.Tensor, noise: torch.Tensor | None) -> tuple[torch.Tensor, Hidden, Hidden]:
        """One inference step from the prior; ``noise`` None uses z = μ. Returns (code, prior h, generator h).

        Takes and returns bare hidden tuples rather than a :class:`VAEState` to keep the per-step
        overhead of the generation loop low.
        """
        mu, logvar, prior_hidden = self.prior(torch.cat([gate, fused], dim=-1), prior_hidden, position)
        z = mu if noise is None else reparameterize(mu, logvar, noise)
        code, generator_hidden = self.generator(torch.cat([gate, fused, z], dim=-1), generator_hidden, position)
        return code, prior_hidden, generator_hidden
