"""Generation speed and memory of the ``small`` and ``paper`` presets, fp32 / int8 / bf16, CPU or CUDA.

    .venv/bin/python benchmarks/generation.py                       # CPU, both presets, fp32 + int8 + bf16
    .venv/bin/python benchmarks/generation.py --device cuda         # on a GPU (fp32 only)
    .venv/bin/python benchmarks/generation.py --presets small --batches 32 --repeats 5

What is measured, per preset and precision, each in a fresh process (so peak memory is its own):

* **model frames/s**: ``generate_segment`` chained over full 196-frame segments with cached
  text features, as reference numbers for the official generator are measured
  (text encoding excluded);
* **pipeline frames/s**: the whole ``pipe(...)`` call over full segments, de-normalisation and
  joint recovery included;
* **first-segment latency**: ``session.say(new text, seconds=4)`` on a warm pipeline with a
  text never seen before, so the frozen MiniLM encoding is included;
* **peak memory**: the process's peak RSS (``resource``) on CPU, measured in batch order, so
  a row's figure is the peak up to that batch; ``torch.cuda.max_memory_allocated`` on CUDA;
* **int8 / bf16 vs fp32**: the transition jump (the official Transition metric: mean |x[L-1] - x[L]|
  over the normalised dims at each boundary) and the mean relative feature difference, over 16
  samples of the same 4-text script (4 s each) and seed in both precisions.

Weights: the shipped default model when it has the preset's sizes (``small``); otherwise
randomly initialised weights, which run exactly as fast as trained ones (the int8 comparison
of random weights says little about quality, though). Timings are the best of ``--repeats``.

``--presets converted-st2m`` is what ``seqmotion convert-checkpoint --from st2m`` makes of a
released ST2M generator: the official sizes (the ``paper`` preset's) with the official-behaviour
switches, reading CLIP sentence and GloVe word features. CLIP and GloVe are not bundled, so
stand-in features of their widths are used (same speed for the generator; the latency column
then leaves out CLIP's encoding time).
"""

from __future__ import annotations

import argparse
import multiprocessing
import resource
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
import torch

from seqmotion.devices import resolve_device
from seqmotion.model import LengthEstimator, ModelConfig, SequentialMotionGenerator
from seqmotion.model.text_cache import FrozenTextFeatureCache, build_text_feature_cache
from seqmotion.modelio.pretrained import MODEL_CONFIG_FILE, default_model_dir
from seqmotion.official import official_switches
from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline
from seqmotion.pipeline.quantize import cast_rollout_bf16, quantize_int8
from seqmotion.presets import MODEL_SIZE_FIELDS
from seqmotion.representation import Normalizer

TEXTS = (
    "a person walks forward slowly",
    "the person turns around to the left",
    "he sits down on a chair",
    "then stands up and waves with the right hand",
)
SEGMENT_SECONDS = 9.8  # one full model segment, 196 frames
LATENCY_SECONDS = 4.0
QUALITY_SAMPLES = 16  # one sample's transition jumps are noisy; the int8 comparison averages these


class _StandInFeatures:
    """Fixed random features of a frozen encoder's width: one row per text, or per word plus sos/eos."""

    def __init__(self, dim: int, name: str) -> None:
        self.dim = dim
        self.identifier = f"stand-in:{name}:{dim}"

    def _rows(self, count: int, text: str) -> torch.Tensor:
        generator = torch.Generator().manual_seed(sum(map(ord, text)))
        return torch.nn.functional.normalize(torch.randn(count, self.dim, generator=generator), dim=-1)

    def encode_sentences(self, texts: list[str]) -> torch.Tensor:
        return torch.cat([self._rows(1, t) for t in texts])

    def encode_tokens(self, texts: list[str]) -> list[torch.Tensor]:
        return [self._rows(len(t.split()) + 2, t) for t in texts]


def converted_st2m_config() -> ModelConfig:
    """A converted released ST2M generator: the official sizes, switches and text encoders."""
    return ModelConfig(**{**ModelConfig.preset("paper").to_dict(), "global_text_encoder": "clip",
                          "local_text_encoder": "glove", **official_switches("st2m")})


def build_pipeline(preset: str, precision: str, device: torch.device) -> tuple[SequentialMotionPipeline, str]:
    """The shipped model if it has ``preset``'s sizes, else random weights; returns (pipeline, weights label)."""
    folder = default_model_dir()
    if preset == "converted-st2m":
        config = converted_st2m_config()
        features = FrozenTextFeatureCache(_StandInFeatures(config.sentence_feature_dim, "clip"),
                                          _StandInFeatures(config.token_feature_dim + config.pos_dim, "glove"))
        torch.manual_seed(0)
        return _random_pipeline(SequentialMotionGenerator(config, features), precision, device), \
            "random init, stand-in CLIP / GloVe features"
    if (folder / MODEL_CONFIG_FILE).is_file():
        shipped = ModelConfig.load(folder / MODEL_CONFIG_FILE)
        # Sizes decide the speed; training-only switches (posterior_mirror_ratio, ...) do not.
        reference = ModelConfig.preset(preset, shipped.mode)
        if all(getattr(shipped, field) == getattr(reference, field) for field in MODEL_SIZE_FIELDS):
            quantize = None if precision == "fp32" else precision
            return SequentialMotionPipeline.from_pretrained("default", device=str(device), quantize=quantize), \
                "shipped"
    config = ModelConfig.preset(preset)
    torch.manual_seed(0)
    model = SequentialMotionGenerator(config, build_text_feature_cache(config, device=device))
    return _random_pipeline(model, precision, device), "random init"


def _random_pipeline(model: SequentialMotionGenerator, precision: str, device: torch.device
                     ) -> SequentialMotionPipeline:
    estimator = LengthEstimator(model.config)
    model.to(device).eval()
    estimator.to(device).eval()
    if precision == "int8":
        quantize_int8(model)
    elif precision == "bf16":
        cast_rollout_bf16(model)
    return SequentialMotionPipeline(model, Normalizer(np.zeros(263), np.ones(263)), estimator)


def best_time(run, repeats: int, device: torch.device) -> float:
    """Best wall time of ``repeats`` calls of ``run`` (after one warm-up call)."""
    run()
    best = float("inf")
    for _ in range(repeats):
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        started = time.perf_counter()
        run()
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        best = min(best, time.perf_counter() - started)
    return best


def model_rollout(pipe: SequentialMotionPipeline, batch: int, segments: int) -> None:
    """``segments`` chained full-length segments straight from the generator."""
    model, codes, previous = pipe.model, None, None
    generator = torch.Generator().manual_seed(0)
    with torch.inference_mode():
        for i in range(segments):
            text = TEXTS[i % len(TEXTS)]
            result = model.generate_segment([text] * batch, model.config.max_snippets,
                                            prev_texts=None if previous is None else [previous] * batch,
                                            prev_codes=codes, generator=generator)
            codes, previous = result.codes, text


def peak_memory_mb(device: torch.device) -> float:
    if device.type == "cuda":
        return torch.cuda.max_memory_allocated(device) / 2**20
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux


def transition_jumps(pipe: SequentialMotionPipeline, features: np.ndarray, boundaries: Sequence[int]) -> float:
    """The official Transition metric on one motion: mean |x[L-1] - x[L]| of normalised features."""
    normalised = pipe.normalizer.normalize(features.astype(np.float64))
    return float(np.mean([np.abs(normalised[b - 1] - normalised[b]).mean() for b in boundaries]))


def measure(preset: str, precision: str, device_name: str, batches: Sequence[int], segments: int, repeats: int,
            threads: int | None) -> dict[str, Any]:
    """Everything for one preset and precision (runs in its own process)."""
    if threads:
        torch.set_num_threads(threads)
    device = resolve_device(device_name)
    pipe, weights = build_pipeline(preset, precision, device)
    texts = [TEXTS[i % len(TEXTS)] for i in range(segments)]
    durations = [SEGMENT_SECONDS] * segments
    frames = segments * pipe.config.max_segment_frames
    pipe(texts, durations)  # encode the texts once: throughput runs read them from the cache

    session = pipe.session(GenerationOptions(seed=0))
    session.say("a person stands still", LATENCY_SECONDS)  # warm the session path
    latencies = []
    for i in range(max(repeats, 3)):
        started = time.perf_counter()
        session.say(f"a person jumps {i + 2} times on the spot", LATENCY_SECONDS)  # never seen: encoded now
        latencies.append(time.perf_counter() - started)

    rows = []
    for batch in sorted({1, *batches}):
        if device.type == "cuda":
            torch.cuda.reset_peak_memory_stats(device)
        model_time = best_time(lambda b=batch: model_rollout(pipe, b, segments), repeats, device)
        pipe_time = best_time(lambda b=batch: pipe(texts, durations, GenerationOptions(num_samples=b)),
                              repeats, device)
        rows.append({
            "batch": batch, "model_fps": batch * frames / model_time, "pipeline_fps": batch * frames / pipe_time,
            "ms_per_segment": 1000 * model_time / segments, "peak_mb": peak_memory_mb(device),
        })
    # Temperature 1, as the model rollout and the recorded figures (speed does not depend on it).
    samples = pipe(list(TEXTS), [LATENCY_SECONDS] * len(TEXTS),
                   GenerationOptions(seed=0, num_samples=QUALITY_SAMPLES)).motions
    return {
        "preset": preset, "precision": precision, "weights": weights, "device": str(device),
        "threads": torch.get_num_threads(), "latency_ms": 1000 * float(np.median(latencies)), "rows": rows,
        "features": np.stack([m.features for m in samples]),
        "transition": float(np.mean([transition_jumps(pipe, m.features, m.transitions) for m in samples])),
    }


def run_isolated(arguments: tuple) -> dict[str, Any]:
    """:func:`measure` in a fresh process, so its peak RSS is not inflated by earlier runs."""
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(measure, *arguments).result()


THROUGHPUT_HEADER = (
    "| preset | weights | device | precision | batch | model frames/s | pipeline frames/s | ms / segment "
    "| peak memory (MB) |\n|---|---|---|---|---|---|---|---|---|"
)


def throughput_rows(result: dict[str, Any]) -> str:
    """One markdown row per batch size of one preset and precision."""
    return "\n".join(
        f"| {result['preset']} | {result['weights']} | {result['device']} ({result['threads']} threads) | "
        f"{result['precision']} | {row['batch']} | {row['model_fps']:,.0f} | {row['pipeline_fps']:,.0f} | "
        f"{row['ms_per_segment']:.1f} | {row['peak_mb']:,.0f} |"
        for row in result["rows"]
    )


def latency_and_precision_table(results: list[dict[str, Any]]) -> str:
    """Latency, transition jump and the int8 change relative to fp32, per preset and precision."""
    lines = ["| preset | precision | first-segment latency, 4 s new text (ms) | transition jump "
             "| mean rel. feature change vs fp32 |", "|---|---|---|---|---|"]
    fp32 = {r["preset"]: r for r in results if r["precision"] == "fp32"}
    for r in results:
        change = "—"
        if r["precision"] != "fp32" and r["preset"] in fp32:
            reference = fp32[r["preset"]]["features"]
            change = f"{np.abs(r['features'] - reference).mean() / np.abs(reference).mean():.4f}"
        lines.append(f"| {r['preset']} | {r['precision']} | {r['latency_ms']:.1f} | {r['transition']:.4f} | {change} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--presets", nargs="+", default=["small", "paper"],
                        choices=["tiny", "small", "paper", "converted-st2m"])
    parser.add_argument("--precisions", nargs="+", default=None, choices=["fp32", "int8", "bf16"],
                        help="default: fp32, int8 and bf16 on CPU, fp32 and bf16 on CUDA")
    parser.add_argument("--device", default="cpu", help="cpu, cuda or auto (default cpu)")
    parser.add_argument("--batches", nargs="+", type=int, default=[32, 128], help="batch sizes besides 1")
    parser.add_argument("--segments", type=int, default=2, help="full 196-frame segments per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats; the best is reported")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's choice)")
    args = parser.parse_args(argv)
    device = resolve_device(args.device)
    precisions = args.precisions or (["fp32", "int8", "bf16"] if device.type == "cpu" else ["fp32", "bf16"])
    if device.type != "cpu" and "int8" in precisions:
        parser.error("int8 dynamic quantisation runs on the CPU only")
    results = []
    print(THROUGHPUT_HEADER, flush=True)
    for preset in args.presets:
        for precision in precisions:
            result = run_isolated((preset, precision, args.device, args.batches, args.segments, args.repeats,
                                   args.threads))
            results.append(result)
            print(throughput_rows(result), flush=True)  # as they come: a long run still reports what it has
    print()
    print(latency_and_precision_table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
