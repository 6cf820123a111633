"""Temporal VAE cells and the losses of Eq. 5-6."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from torch import nn

from seqmotion.model import ModelConfig
from seqmotion.model.losses import (
    combine_losses,
    gaussian_kl,
    generator_losses,
    loss_weights,
    masked_smooth_l1,
    motion_amplitude_loss,
    root_path_loss,
    transition_loss,
)
from seqmotion.model.vae import TemporalVAE, reparameterize


def test_vae_step_shapes_and_state() -> None:
    torch.manual_seed(0)
    cfg = ModelConfig.preset("tiny")
    vae = TemporalVAE(cfg)
    batch, c, a, z, h = 3, cfg.code_dim, cfg.att_dim, cfg.latent_dim, cfg.hidden_dim
    state = vae.initial_state(torch.randn(batch, h), with_posterior=True)
    positions = vae.positional_terms(torch.tensor([5, 2, 1]), 5)
    assert positions.shape == (5, batch, h)
    # tta counts down to 1 on a sample's last step, then stays 0.
    assert torch.equal(positions[1, 1], vae.position_table[1]) and torch.equal(positions[4, 1], vae.position_table[0])
    step = vae.train_step(torch.randn(batch, c), torch.randn(batch, c), torch.randn(batch, a), state,
                          positions[0], torch.randn(batch, z))
    assert step.code.shape == (batch, c)
    assert step.mu_prior.shape == step.logvar_posterior.shape == (batch, z)
    assert step.state.query.shape == (batch, h) and step.state.posterior is not None
    code, prior_h, gen_h = vae.sample_step(torch.randn(batch, c), torch.randn(batch, a), state.prior,
                                           state.generator, positions[0], None)
    assert code.shape == (batch, c) and len(prior_h) == len(gen_h) == cfg.num_gru_layers


def test_stacked_layers_feed_each_other() -> None:
    cfg = dataclasses.replace(ModelConfig.preset("tiny"), num_gru_layers=2)
    torch.manual_seed(0)
    vae = TemporalVAE(cfg)
    state = vae.initial_state(torch.randn(2, cfg.hidden_dim), with_posterior=False)
    x = torch.randn(2, cfg.code_dim + cfg.att_dim)
    position = torch.zeros(2, cfg.hidden_dim)
    _, _, hidden = vae.prior(x, state.prior, position)
    first = vae.prior.cells[0](vae.prior.embed(x), state.prior[0])
    assert torch.allclose(hidden[0], first)
    assert torch.allclose(hidden[1], vae.prior.cells[1](first, state.prior[1]))


def test_reparameterize_uses_the_given_noise() -> None:
    mu, logvar, noise = torch.tensor([1.0, -2.0]), torch.log(torch.tensor([4.0, 0.25])), torch.tensor([0.5, 2.0])
    assert torch.allclose(reparameterize(mu, logvar, noise), torch.tensor([2.0, -1.0]))


def test_kl_matches_torch_distributions_and_ignores_padding() -> None:
    torch.manual_seed(0)
    mu_q, lv_q, mu_p, lv_p = (torch.randn(2, 4, 3) for _ in range(4))
    valid = torch.tensor([[True, True, True, True], [True, False, False, False]])
    q = torch.distributions.Normal(mu_q, (0.5 * lv_q).exp())
    p = torch.distributions.Normal(mu_p, (0.5 * lv_p).exp())
    per_step = torch.distributions.kl_divergence(q, p).sum(-1)
    expected = per_step[valid].mean()
    assert torch.allclose(gaussian_kl(mu_q, lv_q, mu_p, lv_p, valid), expected, atol=1e-6)
    assert float(gaussian_kl(mu_q, lv_q, mu_q, lv_q, valid)) == 0.0


def test_masked_smooth_l1_is_smooth_l1_over_valid_entries() -> None:
    pred, target = torch.zeros(2, 3, 4), torch.zeros(2, 3, 4)
    pred[0, 0] = 0.5  # quadratic zone: 0.5 * 0.25 = 0.125 per entry
    pred[0, 1] = 3.0  # linear zone: 3 - 0.5 = 2.5
    pred[1, 2] = 100.0  # padded: ignored
    valid = torch.tensor([[True, True, True], [True, True, False]])
    assert torch.isclose(masked_smooth_l1(pred, target, valid), torch.tensor((0.125 + 2.5) / 5))


def test_transition_loss_is_zero_only_for_matching_frames() -> None:
    last = torch.randn(4, 263)
    assert float(transition_loss(last, last.clone())) == 0.0
    assert torch.isclose(transition_loss(last, last + 0.2), torch.tensor(0.5 * 0.2**2))


def test_loss_weights_of_equation_6() -> None:
    cfg = ModelConfig.preset("tiny")
    one = torch.tensor(1.0)
    terms = {"code": one, "motion": 2 * one, "kl": 3 * one, "transition": 4 * one, "root_path": 5 * one,
             "amplitude": 6 * one}
    # The paper's weights: the root path and amplitude terms (ours) are off.
    assert loss_weights(cfg) == {"code": 1.0, "motion": 1.0, "kl": 0.01, "transition": 0.1, "root_path": 0.0,
                                 "amplitude": 0.0}
    losses = combine_losses(terms, loss_weights(cfg))
    assert torch.isclose(losses.total, torch.tensor(1 + 2 + 0.01 * 3 + 0.1 * 4))
    no_trans = combine_losses(terms, loss_weights(dataclasses.replace(cfg, lambda_trans=0.0)))
    assert torch.isclose(no_trans.total, torch.tensor(3.03))
    assert losses.as_floats()["loss_transition"] == 4.0
    with_path = combine_losses(terms, loss_weights(dataclasses.replace(cfg, lambda_root_path=0.5)))
    assert torch.isclose(with_path.total, losses.total + 2.5)
    assert with_path.as_floats()["loss_root_path"] == 5.0
    with_amplitude = combine_losses(terms, loss_weights(dataclasses.replace(cfg, lambda_amplitude=0.5)))
    assert torch.isclose(with_amplitude.total, losses.total + 3.0)
    assert with_amplitude.as_floats()["loss_amplitude"] == 6.0


def test_combine_losses_refuses_a_missing_or_unknown_term() -> None:
    one = torch.tensor(1.0)
    weights = {"code": 1.0, "motion": 1.0, "kl": 0.01, "transition": 0.1, "root_path": 0.0, "amplitude": 0.0}
    with pytest.raises(ValueError, match=r"the generator loss has the terms"):
        combine_losses({"code": one, "motion": one, "kl": one, "transition": one}, weights)
    with pytest.raises(ValueError, match=r"the generator loss has the terms"):
        combine_losses({"code": one, "motion": one, "kl": one, "transition": one, "root_path": one,
                        "amplitude": one, "extra": one}, weights)


def test_generator_losses_assemble_equation_6_from_masked_terms() -> None:
    codes, target = torch.zeros(2, 3, 4), torch.ones(2, 3, 4)
    code_valid = torch.tensor([[True, True, False], [True, False, False]])
    motion, target_motion = torch.zeros(2, 12, 5), torch.full((2, 12, 5), 0.5)
    frame_valid = torch.ones(2, 12, dtype=torch.bool)
    same = (torch.zeros(2, 3, 6), torch.zeros(2, 3, 6))
    weights = {"code": 1.0, "motion": 2.0, "kl": 0.5, "transition": 0.1, "root_path": 0.0, "amplitude": 0.0}
    losses = generator_losses(codes, target, code_valid, motion, target_motion, frame_valid, same, same,
                              torch.tensor(0.3), weights)
    # SmoothL1 of 1 is 0.5 (masked entries ignored), of 0.5 is 0.125; the KL of equal Gaussians is 0.
    assert torch.isclose(losses.code, torch.tensor(0.5)) and torch.isclose(losses.motion, torch.tensor(0.125))
    assert float(losses.kl) == 0.0
    assert torch.isclose(losses.total, torch.tensor(0.5 + 2 * 0.125 + 0.1 * 0.3))


def test_root_path_loss_sees_a_shrunk_turn_that_the_per_frame_loss_barely_sees() -> None:
    # A 1.2 s turn: the yaw velocity channel (0) is 2 (normalised) on 24 of 96 frames.
    target = torch.zeros(1, 96, 263)
    target[0, 36:60, 0] = 2.0
    shrunk = target.clone()
    shrunk[0, 36:60, 0] = 1.0  # the same turn, half as far
    per_frame = float(nn.functional.l1_loss(shrunk, target))
    path = float(root_path_loss(shrunk, target))
    assert per_frame < 0.001  # one channel of 263 on a quarter of the frames
    # The summed error reaches 24 x 1 over the turn's last frame and stays for the 24-frame span.
    assert path > 50 * per_frame
    assert float(root_path_loss(target, target)) == 0.0
    # Only the root velocity channels count: a joint channel's error is not a path error.
    other = target.clone()
    other[0, :, 10] += 1.0
    assert float(root_path_loss(other, target)) == 0.0


def test_root_path_loss_ignores_padding_and_sums_a_constant_drift_up_to_the_span() -> None:
    target = torch.zeros(2, 48, 263)
    drift = target.clone()
    drift[..., 1] = 0.1  # a constant sideways velocity error
    valid = torch.ones(2, 48, dtype=torch.bool)
    # Running sums of 0.1 per frame: 0.1 * (t + 1) until the 24-frame span, then 2.4; / 24, / 3 channels.
    expected = sum(min(t + 1, 24) * 0.1 for t in range(48)) / 48 / 24 / 3
    assert torch.isclose(root_path_loss(drift, target, valid), torch.tensor(expected), rtol=1e-5)
    padded = drift.clone()
    padded[1, 24:] = 100.0  # garbage past the second sample's length
    valid[1, 24:] = False
    kept = sum(min(t + 1, 24) * 0.1 for t in range(48)) + sum((t + 1) * 0.1 for t in range(24))
    assert torch.isclose(root_path_loss(padded, target, valid), torch.tensor(kept / 72 / 24 / 3), rtol=1e-5)


def test_generator_losses_add_the_root_path_term_only_when_weighted() -> None:
    codes = torch.zeros(1, 3, 4)
    code_valid = torch.ones(1, 3, dtype=torch.bool)
    motion, target_motion = torch.zeros(1, 12, 263), torch.zeros(1, 12, 263)
    target_motion[..., 0] = 1.0
    frame_valid = torch.ones(1, 12, dtype=torch.bool)
    same = (torch.zeros(1, 3, 6), torch.zeros(1, 3, 6))
    weights = {"code": 1.0, "motion": 1.0, "kl": 0.01, "transition": 0.1, "root_path": 0.0, "amplitude": 0.0}
    off = generator_losses(codes, codes, code_valid, motion, target_motion, frame_valid, same, same,
                           torch.tensor(0.0), weights)
    on = generator_losses(codes, codes, code_valid, motion, target_motion, frame_valid, same, same,
                          torch.tensor(0.0), {**weights, "root_path": 2.0})
    assert float(off.root_path) == 0.0  # not computed when off
    expected = root_path_loss(motion, target_motion, frame_valid)
    assert torch.isclose(on.root_path, expected) and float(expected) > 0
    assert torch.isclose(on.total, off.total + 2.0 * expected)


def test_amplitude_loss_punishes_a_glide_but_not_a_stride_out_of_phase() -> None:
    frames = torch.arange(40, dtype=torch.float32)
    stride = torch.sin(frames * 2 * torch.pi / 20)  # a 1 s gait cycle on one channel
    target = torch.zeros(1, 40, 3)
    target[0, :, 0] = stride
    shifted = torch.zeros(1, 40, 3)
    shifted[0, :, 0] = torch.sin(frames * 2 * torch.pi / 20 + 1.5)  # the same stride, another phase
    glide = torch.zeros(1, 40, 3)  # the mean pose: what a frame-by-frame loss prefers under phase doubt
    valid = torch.ones(1, 40, dtype=torch.bool)
    out_of_phase = float(motion_amplitude_loss(shifted, target, valid))
    gliding = float(motion_amplitude_loss(glide, target, valid))
    assert out_of_phase < 0.01 and gliding > 0.2  # spread of a unit sine: 0.707, over 3 channels
    # The frame-by-frame loss says the opposite: the glide is closer than the shifted stride.
    assert float(masked_smooth_l1(glide, target, valid)) < float(masked_smooth_l1(shifted, target, valid))
    # Padded frames do not count; a sample with fewer than 2 real frames is left out.
    padded_target = torch.cat([target, torch.full((1, 8, 3), 50.0)], dim=1)
    padded_glide = torch.cat([glide, torch.zeros(1, 8, 3)], dim=1)
    mask = torch.cat([valid, torch.zeros(1, 8, dtype=torch.bool)], dim=1)
    assert torch.isclose(motion_amplitude_loss(padded_glide, padded_target, mask), torch.tensor(gliding), rtol=1e-5)
    two = torch.cat([padded_glide, padded_glide]), torch.cat([padded_target, padded_target])
    one_frame = torch.cat([mask, torch.zeros(1, 48, dtype=torch.bool)])
    one_frame[1, 0] = True
    assert torch.isclose(motion_amplitude_loss(*two, one_frame), torch.tensor(gliding), rtol=1e-5)
    # Jitter adds no spread once averaged over 5 frames, so it cannot stand in for the stride.
    jitter = torch.zeros(1, 40, 3)
    jitter[0, :, 0] = torch.tensor([1.0, -1.0] * 20) * 0.5**0.5  # the stride's spread, frame to frame
    assert float(motion_amplitude_loss(jitter, target, valid)) > 0.6 * gliding
    assert float(motion_amplitude_loss(jitter, target, valid, smoothing_frames=1)) < 0.2 * gliding
    with pytest.raises(ValueError, match="smoothing_frames"):
        motion_amplitude_loss(glide, target, valid, smoothing_frames=4)
    loss = motion_amplitude_loss(glide.requires_grad_(), target, valid)
    loss.backward()
    assert torch.isfinite(glide.grad).all()  # a still channel keeps a finite gradient


def test_amplitude_loss_channel_weights_make_a_weighted_mean() -> None:
    frames = torch.arange(40, dtype=torch.float32)
    target = torch.zeros(1, 40, 3)
    target[0, :, 0] = torch.sin(frames * 2 * torch.pi / 20)  # only channel 0 moves
    still = torch.zeros(1, 40, 3)
    valid = torch.ones(1, 40, dtype=torch.bool)
    plain = float(motion_amplitude_loss(still, target, valid))
    # Channel 0 counting 4 times as much as each other: 4 of 6 weight units, against 1 of 3.
    weighted = float(motion_amplitude_loss(still, target, valid, channel_weights=torch.tensor([4.0, 1.0, 1.0])))
    assert weighted == pytest.approx(plain * 3 * 4 / 6, rel=1e-5)
    assert float(motion_amplitude_loss(still, target, valid, channel_weights=torch.ones(3))) == pytest.approx(plain)
    with pytest.raises(ValueError, match="channel_weights"):
        motion_amplitude_loss(still, target, valid, channel_weights=torch.ones(2))


def test_generator_losses_need_the_amplitude_term_when_it_is_weighted() -> None:
    codes = torch.zeros(1, 3, 4)
    code_valid = torch.ones(1, 3, dtype=torch.bool)
    motion = torch.zeros(1, 12, 5)
    frame_valid = torch.ones(1, 12, dtype=torch.bool)
    same = (torch.zeros(1, 3, 6), torch.zeros(1, 3, 6))
    weights = {"code": 1.0, "motion": 1.0, "kl": 0.01, "transition": 0.1, "root_path": 0.0, "amplitude": 2.0}
    with pytest.raises(ValueError, match="amplitude term is weighted"):
        generator_losses(codes, codes, code_valid, motion, motion, frame_valid, same, same, torch.tensor(0.0),
                         weights)
    on = generator_losses(codes, codes, code_valid, motion, motion, frame_valid, same, same, torch.tensor(0.0),
                          weights, torch.tensor(0.25))
    assert torch.isclose(on.total, torch.tensor(0.5)) and float(on.amplitude) == 0.25
