"""SequentialMotionGenerator: training forward on pairs, generation, modes and ablation switches."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from safetensors.torch import load_file, save_file

from model_fakes import TEXTS_A, TEXTS_B, random_pair, tiny_model
from seqmotion.errors import InputError
from seqmotion.model import SegmentBatch, SequentialMotionGenerator
from seqmotion.model.generator import _join_segments
from seqmotion.model.losses import transition_loss
from seqmotion.representation import layout


def _forward(model: SequentialMotionGenerator, a: SegmentBatch, b: SegmentBatch, seed: int = 0, **kwargs):
    torch.manual_seed(seed)  # posterior noise and teacher-forcing draws
    return model.forward_pair(a, b, **kwargs)


def test_forward_pair_shapes_and_losses() -> None:
    model = tiny_model()
    a, b = random_pair()
    out = _forward(model, a, b)
    assert out.first.codes.shape == out.first.target_codes.shape == (3, 6, 16)
    assert out.first.motion.shape == (3, 24, 263) and out.second.motion.shape == (3, 20, 263)
    assert out.second.mu_prior.shape == (3, 5, 8) and out.first.num_snippets.tolist() == [6, 4, 2]
    floats = out.losses.as_floats()
    assert set(floats) == {"loss", "loss_code", "loss_motion", "loss_kl", "loss_transition", "loss_root_path",
                           "loss_amplitude"}
    assert floats.pop("loss_root_path") == floats.pop("loss_amplitude") == 0.0  # off in the paper's recipe
    assert all(v > 0 for v in floats.values())
    expected = out.losses.code + out.losses.motion + 0.01 * out.losses.kl + 0.1 * out.losses.transition
    assert torch.isclose(out.loss, expected)
    # Eq. 5 ties A's last real frame to B's first frame.
    last_a = out.first.motion[torch.arange(3), a.lengths - 1]
    assert torch.isclose(out.losses.transition, transition_loss(last_a, out.second.motion[:, 0]))


def test_the_amplitude_term_can_leave_out_the_root_velocity() -> None:
    a, b = random_pair()
    # The first target's root velocity channels made to swing: only a term that reads them notices.
    swing = torch.zeros(263)
    swing[list(layout.ROOT_VELOCITY_CHANNELS)] = 10.0
    a_swinging = SegmentBatch(a.texts, a.motion + torch.sin(torch.arange(24.0))[None, :, None] * swing, a.lengths)
    assert layout.ROOT_VELOCITY_CHANNELS == (0, 1, 2, 193, 194, 195)
    for root_velocity in (True, False):
        model = tiny_model(lambda_amplitude=1.0, amplitude_root_velocity=root_velocity).eval()
        out = _forward(model, a, b, teacher_forcing=False)
        # The same predictions scored against both targets (the posterior reads the target too).
        swinging = model._losses([out.first, out.second], [a_swinging, b], out.losses.transition).amplitude
        assert out.losses.amplitude > 0
        if root_velocity:
            assert swinging > out.losses.amplitude + 0.02
        else:
            assert torch.isclose(swinging, out.losses.amplitude, rtol=1e-6)


def test_the_amplitude_root_weight_makes_the_root_count_more() -> None:
    a, b = random_pair()
    # The first target's root channels (yaw rate, travel, height) made to swing.
    swing = torch.zeros(263)
    swing[layout.ROOT] = 10.0
    a_swinging = SegmentBatch(a.texts, a.motion + torch.sin(torch.arange(24.0))[None, :, None] * swing, a.lengths)
    increase = {}
    for weight in (1.0, 16.0):
        model = tiny_model(lambda_amplitude=1.0, amplitude_root_weight=weight).eval()
        out = _forward(model, a, b, teacher_forcing=False)
        swinging = model._losses([out.first, out.second], [a_swinging, b], out.losses.transition).amplitude
        increase[weight] = float((swinging - out.losses.amplitude).detach())
    assert increase[1.0] > 0
    # 4 of 263 channels at weight 1; at 16 they are 64 of 323 weight units: ~12.6x the share.
    assert increase[16.0] > 8 * increase[1.0]


def test_padding_in_the_batch_does_not_change_the_losses() -> None:
    model = tiny_model().eval()
    a, b = random_pair()
    reference = _forward(model, a, b, teacher_forcing=False).losses.as_floats()
    noisy_a = SegmentBatch(a.texts, a.motion + 3.0 * (torch.arange(24)[None, :, None] >= a.lengths[:, None, None]),
                           a.lengths)
    # Extra padded frames at the end, too.
    longer_b = SegmentBatch(b.texts, torch.cat([b.motion, torch.randn(3, 8, 263)], dim=1), b.lengths)
    changed = _forward(model, noisy_a, longer_b, teacher_forcing=False).losses.as_floats()
    assert changed == pytest.approx(reference, rel=1e-5, abs=1e-6)


def test_one_optimiser_step_at_a_time_overfits_a_batch() -> None:
    model = tiny_model(seed=3)
    a, b = random_pair(seed=3)
    optimiser = torch.optim.Adam(model.parameter_groups(lr=3e-3, decoder_lr_scale=1.0))
    torch.manual_seed(0)
    history = []
    for _ in range(40):
        out = model.forward_pair(a, b)
        optimiser.zero_grad()
        out.loss.backward()
        optimiser.step()
        history.append(out.loss.item())
    assert sum(history[-5:]) / 5 < 0.7 * sum(history[:5]) / 5


def test_frozen_encoder_gets_no_gradient_and_decoder_has_its_own_rate() -> None:
    model = tiny_model()
    groups = model.parameter_groups(lr=2e-4)
    assert groups[1]["lr"] == pytest.approx(2e-5)
    grouped = {id(p) for g in groups for p in g["params"]}
    assert not any(id(p) in grouped for p in model.autoencoder.encoder.parameters())
    assert {id(p) for p in groups[1]["params"]} == {id(p) for p in model.autoencoder.decoder.parameters()}
    _forward(model, *random_pair()).loss.backward()
    assert all(p.grad is None for p in model.autoencoder.encoder.parameters())
    assert model.transition.tokens.grad is not None and model.transition.tokens.grad.abs().sum() > 0


def test_teacher_forcing_is_one_draw_per_segment(monkeypatch) -> None:
    model = tiny_model().eval()
    a, b = random_pair()
    forced = _forward(model, a, b, teacher_forcing=True)
    free = _forward(model, a, b, teacher_forcing=False)
    assert not torch.allclose(forced.second.codes, free.second.codes)
    draws = []
    original = model._draw_teacher_forcing
    monkeypatch.setattr(model, "_draw_teacher_forcing", lambda override: draws.append(original(override)) or draws[-1])
    _forward(model, a, b)
    assert len(draws) == 2  # one per segment of the pair, each a plain bool for the whole batch
    assert all(isinstance(d, bool) for d in draws)
    torch.manual_seed(0)
    rate = sum(original(None) for _ in range(4000)) / 4000
    assert rate == pytest.approx(0.4, abs=0.03)
    model.config = dataclasses.replace(model.config, teacher_forcing_ratio=1.0)
    assert all(original(None) for _ in range(50))
    model.config = dataclasses.replace(model.config, teacher_forcing_ratio=0.0)
    assert not any(original(None) for _ in range(50))


def _generate(model, texts=("walk forward", "sit down"), counts=(5, 3), seed=0, **kwargs):
    return model.generate_segment(list(texts), list(counts), generator=torch.Generator().manual_seed(seed), **kwargs)


def test_generation_shapes_and_seeded_determinism() -> None:
    model = tiny_model().eval()
    first = _generate(model)
    assert first.codes.shape == (2, 5, 16) and first.motion.shape == (2, 20, 263)
    assert torch.equal(first.motion[1, 12:], torch.zeros(8, 263))  # past the second text's 3 snippets
    assert torch.equal(_generate(model).motion, first.motion)
    assert not torch.allclose(_generate(model, seed=1).motion, first.motion)
    follow = model.generate_segment(["turn left", "stand up"], 4, prev_texts=["walk forward", "sit down"],
                                    prev_codes=first.codes, prev_lengths=first.num_snippets)
    assert follow.motion.shape == (2, 16, 263)


def test_batched_generation_equals_one_at_a_time() -> None:
    model = tiny_model().eval()
    texts, counts = ["a person walks forward slowly", "sit"], [6, 2]
    batched = model.generate_segment(texts, counts, temperature=0.0)
    for i in range(2):
        alone = model.generate_segment(texts[i : i + 1], counts[i], temperature=0.0)
        assert torch.allclose(batched.motion[i, : 4 * counts[i]], alone.motion[0], atol=1e-5)


def _continuation(model, prev_texts, prev_codes, prev_lengths):
    return model.generate_segment(["he sits down", "jump"], [4, 4], prev_texts=prev_texts, prev_codes=prev_codes,
                                  prev_lengths=prev_lengths, temperature=0.0).motion


def _histories():
    torch.manual_seed(5)
    return torch.randn(2, 6, 16), torch.tensor([6, 3]), torch.randn(2, 6, 16)


def test_l2g_switch_decides_whether_the_previous_text_matters() -> None:
    codes, lengths, _ = _histories()
    with_l2g = tiny_model().eval()
    assert not torch.allclose(_continuation(with_l2g, ["walk", "run"], codes, lengths),
                              _continuation(with_l2g, ["crawl", "kneel"], codes, lengths))
    without = tiny_model(use_l2g=False).eval()
    assert not hasattr(without, "previous_text_projection")
    assert torch.equal(_continuation(without, ["walk", "run"], codes, lengths),
                       _continuation(without, ["crawl", "kneel"], codes, lengths))
    _forward(without, *random_pair()).loss.backward()  # still trains


def test_transition_switch_decides_whether_the_previous_motion_matters() -> None:
    codes, lengths, other = _histories()
    with_module = tiny_model().eval()
    assert not torch.allclose(_continuation(with_module, ["walk", "run"], codes, lengths),
                              _continuation(with_module, ["walk", "run"], other, lengths))
    without = tiny_model(use_transition_module=False).eval()
    assert without.transition is None
    start = without.start_codes(2, codes, lengths)
    assert start.shape == (2, 1, 16) and torch.allclose(start[0, 0], without.mean_pose_code())
    assert torch.equal(_continuation(without, ["walk", "run"], codes, lengths),
                       _continuation(without, ["walk", "run"], other, lengths))


@pytest.mark.parametrize("num_tokens", [1, 2, 3, 5])
def test_number_of_transition_tokens(num_tokens: int) -> None:
    model = tiny_model(num_trans_tokens=num_tokens)
    codes, lengths, _ = _histories()
    assert model.start_codes(2, codes, lengths).shape == (2, num_tokens, 16)
    assert model.start_codes(2).shape == (2, num_tokens, 16)  # first segment: over the mean-pose code
    out = _forward(model, *random_pair())
    assert torch.isfinite(out.loss)
    model.eval()
    assert _generate(model, counts=(num_tokens + 1, 1)).codes.shape == (2, num_tokens + 1, 16)


def test_t2m_baseline_ignores_all_history() -> None:
    codes, lengths, other = _histories()
    model = tiny_model(mode="t2m").eval()
    reference = _continuation(model, ["walk", "run"], codes, lengths)
    assert torch.equal(_continuation(model, ["crawl", "kneel"], other, lengths), reference)
    assert torch.equal(_continuation(model, None, None, None), reference)
    out = _forward(model, *random_pair())
    assert torch.isclose(out.loss, out.losses.code + out.losses.motion + 0.01 * out.losses.kl)


def test_compulsion_code_starts_from_the_previous_last_code() -> None:
    codes, lengths, _ = _histories()
    model = tiny_model(mode="compulsion_code").eval()
    start = model.start_codes(2, codes, lengths)
    assert torch.equal(start[:, 0], codes[torch.arange(2), lengths - 1])
    reference = _continuation(model, ["walk", "run"], codes, lengths)
    earlier_changed = codes.clone()
    earlier_changed[:, 0] += 1.0
    assert torch.equal(_continuation(model, ["walk", "run"], earlier_changed, lengths), reference)
    last_changed = codes.clone()
    last_changed[0, 5] += 1.0
    assert not torch.allclose(_continuation(model, ["walk", "run"], last_changed, lengths)[0], reference[0])
    assert torch.allclose(model.start_codes(2)[:, 0], model.mean_pose_code().expand(2, -1))
    _forward(model, *random_pair()).loss.backward()


def test_t2m_joint_trains_on_the_joined_pair() -> None:
    a, b = random_pair()
    joint = _join_segments(a, b)
    assert joint.texts[0] == f"{TEXTS_A[0]}, {TEXTS_B[0]}"
    assert joint.lengths.tolist() == [44, 28, 12] and joint.motion.shape == (3, 44, 263)
    assert torch.equal(joint.motion[1, :16], a.motion[1, :16])
    assert torch.equal(joint.motion[1, 16:28], b.motion[1, :12])
    assert torch.equal(joint.motion[1, 28:], torch.zeros(16, 263))

    model = tiny_model(mode="t2m_joint")
    out = _forward(model, a, b)
    assert out.second is None and out.first.codes.shape == (3, 11, 16)
    assert float(out.losses.transition) == 0.0
    out.loss.backward()
    model.eval()
    model.generate_segment(["sit down"], 4, prev_texts=["walk"])
    assert model.text_features.token_encoder.encoded[-1] == "walk, sit down"
    # Up to two segments' worth of snippets in one go.
    assert model.generate_segment(["sit down"], 98, prev_texts=["walk"]).motion.shape == (1, 392, 263)


def test_weights_round_trip_through_safetensors(tmp_path) -> None:
    model = tiny_model(seed=1).eval()
    state = model.state_dict()
    assert not any("position" in k for k in state)  # derived tables are not stored
    save_file({k: v.contiguous() for k, v in state.items()}, str(tmp_path / "model.safetensors"))
    other = tiny_model(seed=2).eval()
    other.load_state_dict(load_file(str(tmp_path / "model.safetensors")))
    assert torch.equal(_generate(other).motion, _generate(model).motion)


def test_bad_input_is_reported() -> None:
    model = tiny_model().eval()
    with pytest.raises(InputError, match=r"num_snippets must be in \[1, 49\]"):
        model.generate_segment(["walk"], 50)
    with pytest.raises(InputError, match="num_snippets"):
        model.generate_segment(["walk", "run"], [3])
    with pytest.raises(InputError, match="prev_codes must have shape"):
        model.generate_segment(["walk"], 3, prev_codes=torch.randn(1, 4, 5))
    with pytest.raises(InputError, match="multiples of 4"):
        SegmentBatch(["walk"], torch.zeros(1, 8, 263), torch.tensor([6]))
    with pytest.raises(InputError, match="batch sizes disagree"):
        SegmentBatch(["walk", "run"], torch.zeros(1, 8, 263), torch.tensor([8]))
    a, b = random_pair()
    with pytest.raises(InputError, match="263 features"):
        model.forward_pair(SegmentBatch(a.texts, a.motion[..., :259], a.lengths), b)
    bare = SequentialMotionGenerator(model.config)
    with pytest.raises(InputError, match="no frozen text features"):
        bare.generate_segment(["walk"], 3)


# The previous text's words in the fusion memory (an extension; ModelConfig.fusion_previous_words) --


def test_fusion_memory_holds_the_current_then_the_previous_words() -> None:
    model = tiny_model(fusion_previous_words=True).eval()
    cache = model.text_features
    _, current_lengths = cache.token_features(list(TEXTS_B))
    _, previous_lengths = cache.token_features(list(TEXTS_A))
    memory = model.condition(TEXTS_B, TEXTS_A).memory
    width = int(current_lengths.max()) + int(previous_lengths.max())
    assert memory.keys.shape[:2] == memory.values.shape[:2] == memory.valid.shape == (3, width)
    assert memory.valid.sum(dim=1).tolist() == (current_lengths + previous_lengths).tolist()
    # The current words come first, exactly as without the extension.
    plain = tiny_model(fusion_previous_words=False).eval()
    plain.load_state_dict({k: v for k, v in model.state_dict().items() if k != "previous_word_marker"})
    alone = plain.condition(TEXTS_B, TEXTS_A).memory
    columns = alone.keys.shape[1]
    assert torch.equal(memory.keys[:, :columns], alone.keys) and torch.equal(memory.valid[:, :columns], alone.valid)
    # The first segment's previous text is "start": one more word in every row.
    first = model.condition(TEXTS_A).memory
    assert first.valid.sum(dim=1).tolist() == (previous_lengths + cache.token_features(["start"])[1]).tolist()


def test_previous_words_are_marked_and_reach_the_generated_motion() -> None:
    model = tiny_model(fusion_previous_words=True).eval()
    with torch.no_grad():
        model.previous_word_marker.normal_()
    # The same text as current and previous: the marker alone tells the two halves apart.
    memory = model.condition(["a man waves"], ["a man waves"]).memory
    half = memory.keys.shape[1] // 2
    assert not torch.allclose(memory.keys[:, :half], memory.keys[:, half:])
    # With the sentence feature of the previous text held fixed, its words still change the output.
    cache = model.text_features
    left = "a man waves with the left hand"
    cache.sentence_features([left])  # fills the cache entry that the other text will share
    cache._sentences["a man waves with the right hand"] = cache._sentences[left]

    def codes_after(previous: str) -> torch.Tensor:
        return model.generate_segment(["now with the other hand"], 4, prev_texts=[previous],
                                      generator=torch.Generator().manual_seed(0), decode=False).codes

    assert not torch.allclose(codes_after(left), codes_after("a man waves with the right hand"))


def test_previous_word_marker_is_trained() -> None:
    model = tiny_model(fusion_previous_words=True)
    _forward(model, *random_pair()).loss.backward()
    assert model.previous_word_marker.grad is not None and model.previous_word_marker.grad.abs().sum() > 0


@pytest.mark.parametrize("scope", ["all", "prior_mean"])
def test_prior_path_scope_decides_what_the_prior_decoded_losses_train(scope: str) -> None:
    model = tiny_model(prior_ratio=1.0, prior_path_scope=scope)
    a, b = random_pair()
    out = _forward(model, a, b, use_prior=True)
    (out.losses.code + out.losses.motion).backward()  # the reconstruction terms, without the KL

    def grad_norm(params) -> float:
        return sum(float(p.grad.abs().sum()) for p in params if p.grad is not None)

    latent = model.config.latent_dim
    prior_head = model.vae.prior.head
    mean_grad = float(prior_head.weight.grad[:latent].abs().sum())
    variance_grad = float(prior_head.weight.grad[latent:].abs().sum())
    decoder_grad = grad_norm(model.vae.generator.parameters())
    assert mean_grad > 0
    if scope == "all":
        assert decoder_grad > 0 and variance_grad > 0
    else:
        # The decoder and the prior's variance learn from the posterior path and the KL only.
        assert decoder_grad == 0 and variance_grad == 0
        assert grad_norm(model.autoencoder.decoder.parameters()) == 0
        assert all(p.requires_grad for p in model.vae.generator.parameters())  # restored
        assert grad_norm(model.fusion.parameters()) > 0  # the text path still learns from it


def test_prior_path_scope_is_checked() -> None:
    with pytest.raises(InputError, match="prior_path_scope"):
        tiny_model(prior_path_scope="decoder")


def _mirror_normalizer():
    from seqmotion.representation import Normalizer

    g = torch.Generator().manual_seed(3)
    return Normalizer(torch.randn(263, generator=g).double().numpy(),
                      (torch.rand(263, generator=g) + 0.5).double().numpy())


def test_posterior_mirror_feeds_the_posterior_the_mirror_image_only() -> None:
    from seqmotion.representation.mirror import mirror_features

    normalizer = _mirror_normalizer()
    # Without dropout, so the extra draw of the mirror choice does not change any other draw
    # that the first step depends on.
    mirroring = tiny_model(posterior_mirror_ratio=1.0, trans_dropout=0.0, ae_dropout=0.0)
    plain = tiny_model(posterior_mirror_ratio=0.0, trans_dropout=0.0, ae_dropout=0.0)
    plain.load_state_dict(mirroring.state_dict())
    mirroring.set_feature_normalizer(normalizer)
    a, b = random_pair()
    valid = (torch.arange(a.motion.shape[1]).unsqueeze(0) < a.lengths.unsqueeze(1)).unsqueeze(-1)
    raw = torch.from_numpy(normalizer.denormalize(a.motion.double().numpy()))
    mirrored_motion = torch.from_numpy(normalizer.normalize(mirror_features(raw).numpy())).float() * valid
    mirrored_a = dataclasses.replace(a, motion=mirrored_motion)

    out = _forward(mirroring, a, b, teacher_forcing=False, use_prior=False)
    reference = _forward(plain, mirrored_a, b, teacher_forcing=False, use_prior=False)
    unmirrored = _forward(plain, a, b, teacher_forcing=False, use_prior=False)
    # The first step's posterior depends on the codes it reads, not on the noise draws.
    torch.testing.assert_close(out.first.mu_posterior[:, 0], reference.first.mu_posterior[:, 0], atol=1e-5, rtol=0)
    assert not torch.allclose(out.first.mu_posterior[:, 0], unmirrored.first.mu_posterior[:, 0], atol=1e-3)
    # The losses and the teacher still use the true target.
    torch.testing.assert_close(out.first.target_codes, unmirrored.first.target_codes)


def test_posterior_mirror_is_off_outside_training_and_needs_the_normaliser() -> None:
    mirroring = tiny_model(posterior_mirror_ratio=1.0)
    plain = tiny_model(posterior_mirror_ratio=0.0)
    plain.load_state_dict(mirroring.state_dict())
    a, b = random_pair()
    with pytest.raises(InputError, match="set_feature_normalizer"):
        _forward(mirroring, a, b)
    mirroring.eval()
    plain.eval()
    out = _forward(mirroring, a, b, teacher_forcing=False, use_prior=True)
    reference = _forward(plain, a, b, teacher_forcing=False, use_prior=True)
    torch.testing.assert_close(out.first.codes, reference.first.codes)


def test_next_gate_code_reads_the_transition_codes_first_then_the_given_code() -> None:
    from seqmotion.model.generator import next_gate_code

    start = torch.arange(2 * 3 * 4, dtype=torch.float32).reshape(2, 3, 4)  # K = 3 start codes
    otherwise = torch.full((2, 4), -1.0)
    assert torch.equal(next_gate_code(start, 0, otherwise), start[:, 1])
    assert torch.equal(next_gate_code(start, 1, otherwise), start[:, 2])
    assert next_gate_code(start, 2, otherwise) is otherwise
    assert next_gate_code(start[:, :1], 0, otherwise) is otherwise


def test_posterior_travel_scale_view_scales_the_root_and_keeps_the_limbs(golden_features, golden_mean_std) -> None:
    from seqmotion.representation import Normalizer, features_to_joints, layout

    mean, std = golden_mean_std
    normalizer = Normalizer(mean, std)
    model = tiny_model(posterior_travel_scale=2.0)
    model.set_feature_normalizer(normalizer)
    raw = golden_features.astype(np.float64)
    normalised = torch.from_numpy(normalizer.normalize(raw)).float()[None].repeat(3, 1, 1)
    views = model._scale_travel(normalised, torch.tensor([1.0, 2.0, 0.5])).double().numpy()
    views = normalizer.denormalize(views)
    np.testing.assert_allclose(views[0], raw, atol=1e-4)  # s = 1 leaves the motion as it is
    joints = features_to_joints(raw)
    path = np.linalg.norm(np.diff(joints[:, 0, [0, 2]], axis=0), axis=-1).sum()
    for view, scale in ((views[1], 2.0), (views[2], 0.5)):
        scaled = features_to_joints(view)
        scaled_path = np.linalg.norm(np.diff(scaled[:, 0, [0, 2]], axis=0), axis=-1).sum()
        assert scaled_path == pytest.approx(scale * path, rel=1e-3)
        np.testing.assert_allclose(view[:, layout.ROOT_YAW_VEL], scale * raw[:, layout.ROOT_YAW_VEL], atol=1e-6)
        # Heading-relative positions and rotations (the limbs) are untouched.
        np.testing.assert_allclose(view[:, layout.RIC], raw[:, layout.RIC], atol=1e-4)
        np.testing.assert_allclose(view[:, layout.ROT6D], raw[:, layout.ROT6D], atol=1e-4)


def test_posterior_travel_scale_changes_only_what_the_posterior_reads() -> None:
    normalizer = _mirror_normalizer()
    scaling = tiny_model(posterior_travel_scale=3.0, trans_dropout=0.0, ae_dropout=0.0)
    plain = tiny_model(trans_dropout=0.0, ae_dropout=0.0)
    plain.load_state_dict(scaling.state_dict())
    scaling.set_feature_normalizer(normalizer)
    a, b = random_pair()
    out = _forward(scaling, a, b, teacher_forcing=False, use_prior=False)
    unscaled = _forward(plain, a, b, teacher_forcing=False, use_prior=False)
    assert not torch.allclose(out.first.mu_posterior[:, 0], unscaled.first.mu_posterior[:, 0], atol=1e-4)
    torch.testing.assert_close(out.first.target_codes, unscaled.first.target_codes)
    scaling.eval()
    plain.eval()
    torch.testing.assert_close(_forward(scaling, a, b, use_prior=True).first.codes,
                               _forward(plain, a, b, use_prior=True).first.codes)
    for bad in (0.5, 11.0):
        with pytest.raises(InputError, match="posterior_travel_scale"):
            tiny_model(posterior_travel_scale=bad)


def _gradients(model: SequentialMotionGenerator, a: SegmentBatch, b: SegmentBatch, teacher_forcing: bool):
    model.zero_grad()
    out = _forward(model, a, b, teacher_forcing=teacher_forcing, use_prior=False)
    out.loss.backward()
    return out.loss.detach(), {n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None}


def test_feedback_gradient_reaches_through_the_fed_back_code_only_when_free_running() -> None:
    feedback = tiny_model(feedback_gradient=True, trans_dropout=0.0, ae_dropout=0.0)
    detached = tiny_model(trans_dropout=0.0, ae_dropout=0.0)
    detached.load_state_dict(feedback.state_dict())
    a, b = random_pair()
    for teacher_forcing in (True, False):
        loss_f, grads_f = _gradients(feedback, a, b, teacher_forcing)
        loss_d, grads_d = _gradients(detached, a, b, teacher_forcing)
        torch.testing.assert_close(loss_f, loss_d)  # the forward pass is the same
        same = all(torch.allclose(grads_f[n], grads_d[n], atol=1e-7) for n in grads_d)
        # Teacher forcing feeds the target's codes: nothing to reach through.
        assert same is teacher_forcing
