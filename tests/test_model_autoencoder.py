"""Motion autoencoder: shapes, exact padding, mean-pose code, window loss."""

from __future__ import annotations

import pytest
import torch

from seqmotion.errors import InputError
from seqmotion.model import ModelConfig, MotionAutoencoder, autoencoder_loss
from seqmotion.model.losses import root_path_loss


@pytest.fixture()
def autoencoder() -> MotionAutoencoder:
    torch.manual_seed(0)
    return MotionAutoencoder(ModelConfig.preset("tiny")).eval()


@pytest.mark.parametrize("frames", [4, 8, 24, 196])
def test_round_trip_shapes_for_multiples_of_four(autoencoder: MotionAutoencoder, frames: int) -> None:
    motion = torch.randn(2, frames, 263)
    out = autoencoder(motion)
    assert out.codes.shape == (2, frames // 4, 16)
    assert out.reconstruction.shape == (2, frames, 263)
    assert torch.isfinite(out.reconstruction).all()


def test_lengths_must_be_multiples_of_four(autoencoder: MotionAutoencoder) -> None:
    with pytest.raises(InputError, match="multiple of 4"):
        autoencoder.encode(torch.randn(1, 10, 263))
    with pytest.raises(InputError, match="263"):
        autoencoder.encode(torch.randn(1, 8, 259))


def test_contacts_are_not_read(autoencoder: MotionAutoencoder) -> None:
    motion = torch.randn(1, 16, 263)
    changed = motion.clone()
    changed[..., -4:] = 1.0
    assert torch.equal(autoencoder.encode(motion), autoencoder.encode(changed))


def test_padded_batch_equals_each_sample_alone(autoencoder: MotionAutoencoder) -> None:
    lengths = torch.tensor([20, 8, 4])
    motion = torch.randn(3, 20, 263)
    codes = autoencoder.encode(motion, lengths)
    # Garbage in the padding must not matter either.
    noisy = motion + 5.0 * (torch.arange(20)[None, :, None] >= lengths[:, None, None])
    assert torch.allclose(autoencoder.encode(noisy, lengths), codes, atol=1e-6)
    for b, length in enumerate(lengths.tolist()):
        alone = autoencoder.encode(motion[b : b + 1, :length])
        assert torch.allclose(codes[b, : length // 4], alone[0], atol=1e-5)
    snippets = lengths // 4
    decoded = autoencoder.decode(codes, snippets)
    for b, n in enumerate(snippets.tolist()):
        alone = autoencoder.decode(codes[b : b + 1, :n])
        assert torch.allclose(decoded[b, : 4 * n], alone[0], atol=1e-5)


def test_mean_pose_code_is_the_code_of_zero_frames(autoencoder: MotionAutoencoder) -> None:
    autoencoder.train()  # dropout on: the mean-pose code must still be deterministic
    code = autoencoder.mean_pose_code()
    expected = autoencoder.eval().encode(torch.zeros(1, 4, 263))[0, 0]
    assert code.shape == (16,)
    assert torch.allclose(code, expected)


def test_window_loss_terms_and_training_reduce_it() -> None:
    torch.manual_seed(1)
    cfg = ModelConfig.preset("tiny")
    ae = MotionAutoencoder(cfg)
    # Smooth, low-rank motion that a 16-d code per 4 frames can represent.
    t = torch.linspace(0, 3, 24)[None, :, None]
    windows = torch.sin(t * torch.randn(8, 1, 3) + torch.randn(8, 1, 3)) @ torch.randn(3, 263) * 0.5
    out = ae(windows)
    losses = autoencoder_loss(windows, out, cfg.ae_lambda_sparsity, cfg.ae_lambda_smooth, cfg.lambda_root_path)
    assert torch.isclose(losses.reconstruction, (out.reconstruction - windows).abs().mean())
    assert torch.isclose(losses.sparsity, out.codes.abs().mean())
    assert torch.isclose(losses.smoothness, (out.codes[:, 1:] - out.codes[:, :-1]).abs().mean())
    expected_total = losses.reconstruction + 0.001 * losses.sparsity + 0.001 * losses.smoothness
    assert torch.isclose(losses.total, expected_total)
    assert set(losses.as_floats()) == {"ae_total", "ae_reconstruction", "ae_sparsity", "ae_smoothness",
                                       "ae_root_path"}
    # The root path term is logged when off, and weighted into the total when on.
    assert torch.isclose(losses.root_path, root_path_loss(out.reconstruction, windows))
    weighted = autoencoder_loss(windows, out, cfg.ae_lambda_sparsity, cfg.ae_lambda_smooth, 2.0)
    assert torch.isclose(weighted.total, expected_total + 2.0 * losses.root_path)

    optimiser = torch.optim.Adam(ae.parameters(), lr=3e-3)
    first = None
    for _ in range(40):
        loss = autoencoder_loss(windows, ae(windows), 0.001, 0.001, 0.0).total
        first = loss.item() if first is None else first
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    assert loss.item() < 0.6 * first
