"""``seqmotion train {autoencoder,generator,decoder,length,evaluator}``: train one stage into a folder.

The model stages share one ``--out`` folder and must be given the same ``--preset``,
``--mode`` and ablation options (the folder's ``model_config.json`` records them and a mismatch
is refused). ``decoder`` is optional and ours: after the generator, it refines the motion
decoder alone, on real motion and on the generator's own codes, with a velocity term
(:mod:`seqmotion.training.decoder_trainer`).
Training resumes from the folder's ``state/`` unless ``--no-resume``. Under
``torchrun --nproc_per_node N -m seqmotion.cli train ...`` the model stages run data-parallel.

``evaluator`` trains the text-motion matching evaluator that ``seqmotion evaluate`` uses into
its own folder (``--preset paper`` is T2M's official size); it takes no model options.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
from pathlib import Path
from typing import get_args

from seqmotion.cli.options import (
    add_device,
    add_output,
    add_seed,
    add_threads,
    add_word_features,
    non_negative_int,
    positive_int,
)
from seqmotion.errors import InputError
from seqmotion.model.config import PRESET_NAMES, Mode, ModelConfig
from seqmotion.training.config import STAGES, StageTrainConfig, train_preset


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text}")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train",
        help="train the autoencoder, generator, decoder or length estimator of a model, or an evaluator",
        description="Train one stage of a model into the model folder --out: first 'autoencoder', then "
        "'generator' (reads the folder's autoencoder), then optionally 'decoder' (refines the generator's motion "
        "decoder on real motion for smoother transitions; not in the paper), and 'length' (independent). --data "
        "is a sequential dataset (the built-in corpus, or the paper's layout) or a HumanML3D folder. The 'small' "
        "preset trains all four stages on the built-in corpus on two CPU cores (docs/training.md). 'evaluator' "
        "trains the text-motion matching evaluator of `seqmotion evaluate` into its own folder.",
    )
    parser.add_argument("stage", choices=STAGES, help="which stage to train")
    parser.add_argument("--data", type=Path, required=True, metavar="DIR",
                        help="sequential dataset root (joint_vecs/, texts/, train/val split files, Mean/Std.npy) "
                        "or HumanML3D folder (new_joint_vecs/, texts/, ...)")
    parser.add_argument("--preset", default="small", metavar="P",
                        help=f"model and training sizes: {', '.join(PRESET_NAMES)} (default small)")
    add_output(parser, "folder", help_text="model folder to train into (created if needed)")
    parser.add_argument("--mode", default="st2m", metavar="MODE",
                        help=f"the paper's model or a baseline: {', '.join(get_args(Mode))} (default st2m)")
    add_device(parser)
    parser.add_argument("--max-steps", type=positive_int, default=None, metavar="N",
                        help="stop after N optimiser steps (in total, resumes included)")
    parser.add_argument("--epochs", type=positive_int, default=None, metavar="N",
                        help="number of epochs (generator: cap on the total number of curriculum sub-epochs)")
    add_seed(parser)
    parser.add_argument("--workers", type=non_negative_int, default=0, metavar="N",
                        help="data-loading worker processes (default 0: load in the training process)")
    add_threads(parser)
    parser.add_argument("--tensorboard", action="store_true", help="also log to TensorBoard (OUT/logs/tensorboard)")
    parser.add_argument("--resume", action=argparse.BooleanOptionalAction, default=True,
                        help="continue from OUT/state/ if a previous run of this stage left one (default: yes); "
                        "a resume refuses another --seed")
    parser.add_argument("--force-new", dest="resume", action="store_false",
                        help="start this stage over in OUT, whatever a previous run left (the same as --no-resume)")
    ablation = parser.add_argument_group("ablations (paper Tab. 4-5)")
    ablation.add_argument("--no-l2g", action="store_true", help="without local-to-global semantic fusion")
    ablation.add_argument("--no-transition", action="store_true", help="without the transition reasoning module")
    ablation.add_argument("--trans-tokens", type=positive_int, default=None, metavar="K",
                          help="number K of learnable transition tokens (default 2)")
    ablation.add_argument("--lambda-trans", type=_non_negative_float, default=None, metavar="X",
                          help="weight of the transition loss (default 0.1)")
    ablation.add_argument("--lambda-kl", type=_non_negative_float, default=None, metavar="X",
                          help="weight of the KL term between the VAE's posterior and prior (default 0.01)")
    ablation.add_argument("--no-curriculum", action="store_true",
                          help="train the generator on all lengths from the start (no segmented training)")
    extension = parser.add_argument_group("extensions (not in the paper)")
    extension.add_argument("--extra-data", type=Path, action="append", default=[], metavar="DIR",
                           help="also train on this folder's train/val splits (repeatable): e.g. real mocap "
                                "imported with `seqmotion data import-bvh`; the normaliser stays --data's. A "
                                "sequential folder adds pairs, a clip folder single motions (docs/training.md)")
    extension.add_argument("--fusion-previous-words", action="store_true",
                           help="the L2G attention also reads the previous text's words (measured in "
                                "docs/training.md; the shipped default is trained without it)")
    extension.add_argument("--prior-ratio", type=_non_negative_float, default=None, metavar="P",
                           help="generator: share of training segments decoded from the prior's z instead of the "
                                "posterior's (default 0, the paper; trains the path generation uses)")
    extension.add_argument("--prior-path-scope", choices=("all", "prior_mean"), default=None,
                           help="generator: what the prior-decoded segments of --prior-ratio train: 'all' modules "
                                "(default) or only the prior's mean and the text path ('prior_mean': the decoder "
                                "keeps using z, see docs/training.md)")
    extension.add_argument("--posterior-mirror", type=_non_negative_float, default=None, metavar="P",
                           help="generator: share of training segments whose posterior sees the left/right mirror "
                                "image of the target, so the decoder takes side and turn direction from the text "
                                "(default 0, the paper; docs/training.md)")
    extension.add_argument("--posterior-travel-scale", type=float, default=None, metavar="F",
                           help="generator: the posterior sees the target travelling and turning s times as fast, "
                                "s drawn in [1/F, F] per segment, so the decoder takes distance and angle from "
                                "the text (default 1: off; docs/training.md)")
    extension.add_argument("--lambda-root-path", type=_non_negative_float, default=None, metavar="X",
                           help="weight of the root path loss (the root's heading and travel error summed over "
                                "1.2 s) in every stage's motion reconstruction; without it turns come out "
                                "shrunk (default 0, the paper; pass the same value to every stage; "
                                "docs/training.md)")
    extension.add_argument("--lambda-amplitude", type=_non_negative_float, default=None, metavar="X",
                           help="generator: weight of the amplitude loss (each channel's spread over a segment "
                                "against the target's), which asks a free-running rollout to keep stepping "
                                "(default 0, the paper; docs/training.md)")
    extension.add_argument("--amplitude-without-root-velocity", action="store_true",
                           help="generator: leave the root's velocity channels out of the amplitude loss, whose "
                                "spread says how much a velocity varies, not how far a segment goes "
                                "(docs/training.md)")
    extension.add_argument("--amplitude-root-weight", type=_non_negative_float, default=None, metavar="W",
                           help="generator: how much each root channel (yaw rate, travel velocity, height) counts in "
                                "the amplitude loss against one other channel (default 1; docs/training.md)")
    extension.add_argument("--teacher-forcing", type=_non_negative_float, default=None, metavar="P",
                           help="generator: share of training segments fed the target's previous code instead of "
                                "their own (default 0.4, T2M's; docs/training.md)")
    extension.add_argument("--feedback-gradient", action="store_true",
                           help="generator: backpropagate through the code a free-running training segment feeds "
                                "back as the next step's input (the paper detaches it; docs/training.md)")
    extension.add_argument("--max-sub-epochs", type=positive_int, default=None, metavar="N",
                           help="generator: at most N sub-epochs per curriculum stage (small preset 4)")
    extension.add_argument("--final-stage-sub-epochs", type=positive_int, default=None, metavar="N",
                           help="generator: let the last (full-length) curriculum stage run up to N sub-epochs")
    extension.add_argument("--final-stage-average-from", type=positive_int, default=None, metavar="N",
                           help="generator: save the mean of the weights at the end of the last stage's "
                                "sub-epochs N, N+1, ... instead of the last weights (stochastic weight "
                                "averaging; docs/training.md)")
    extension.add_argument("--init-from", default=None, metavar="MODEL",
                           help="fine-tune this trained model ('default' or a folder). generator: start from "
                                "its generator, autoencoder and normaliser, at the full-length curriculum stage "
                                "(docs/training.md, eleventh try); a folder whose autoencoder was fine-tuned from "
                                "the same model keeps that autoencoder. autoencoder: start from its autoencoder "
                                "and normaliser, so its generator can follow onto a new corpus (thirteenth try)")
    extension.add_argument("--curriculum-patience", type=positive_int, default=None, metavar="N",
                           help="generator: a curriculum stage ends after N sub-epochs in a row without a new "
                                "validation minimum (default 3, ST2M's); N at least the stage's cap turns the "
                                "early stop off, so every stage runs its full budget (docs/training.md)")
    extension.add_argument("--lambda-velocity", type=_non_negative_float, default=None, metavar="X",
                           help="decoder: weight of the frame-to-frame velocity term (default 1.0)")
    extension.add_argument("--ae-root-path", type=_non_negative_float, default=None, metavar="X",
                           help="autoencoder: weight of the root path loss in this stage (default: the model's "
                                "--lambda-root-path); with --ae-root-path-from-step, only for the last steps")
    extension.add_argument("--ae-root-path-from-step", type=non_negative_int, default=None, metavar="N",
                           help="autoencoder: the root path term counts from optimiser step N on (default 0); "
                                "added late it keeps the body accurate (docs/training.md)")
    extension.add_argument("--ae-root-path-lr", type=float, default=None, metavar="LR",
                           help="autoencoder: the learning rate from --ae-root-path-from-step on (default: the "
                                "preset's)")
    extension.add_argument("--decoder-root-path", type=_non_negative_float, default=None, metavar="X",
                           help="decoder: weight of the root path loss in this stage (default: the model's "
                                "--lambda-root-path); refines a decoder trained without it")
    extension.add_argument("--generated-weight", type=_non_negative_float, default=None, metavar="X",
                           help="decoder: weight of the term on the generator's own codes of training pairs "
                                "(small preset 1.0; 0 refines on real motion's codes only)")
    extension.add_argument("--repeat-other-side", type=positive_int, default=None, metavar="N",
                           help="generator: list each training pair whose second text means the other side of "
                                "the first (\"now with the other hand\", built-in corpus labels) N times")
    add_word_features(parser)
    parser.set_defaults(func=run)


def _check_evaluator_options(args: argparse.Namespace) -> None:
    """The evaluator has no generator: refuse model options rather than silently ignore them."""
    given = [flag for flag, on in (("--mode", args.mode != "st2m"), ("--no-l2g", args.no_l2g),
                                   ("--no-transition", args.no_transition),
                                   ("--trans-tokens", args.trans_tokens is not None),
                                   ("--lambda-trans", args.lambda_trans is not None),
                                   ("--lambda-kl", args.lambda_kl is not None),
                                   ("--prior-ratio", args.prior_ratio is not None),
                                   ("--prior-path-scope", args.prior_path_scope is not None),
                                   ("--posterior-mirror", args.posterior_mirror is not None),
                                   ("--posterior-travel-scale", args.posterior_travel_scale is not None),
                                   ("--lambda-root-path", args.lambda_root_path is not None),
                                   ("--lambda-amplitude", args.lambda_amplitude is not None),
                                   ("--amplitude-without-root-velocity", args.amplitude_without_root_velocity),
                                   ("--amplitude-root-weight", args.amplitude_root_weight is not None),
                                   ("--no-curriculum", args.no_curriculum),
                                   ("--curriculum-patience", args.curriculum_patience is not None),
                                   ("--fusion-previous-words", args.fusion_previous_words),
                                   ("--feedback-gradient", args.feedback_gradient),
                                   ("--teacher-forcing", args.teacher_forcing is not None),
                                   ("--extra-data", bool(args.extra_data))) if on]
    if given:
        raise InputError(f"{', '.join(given)} only apply to the model stages, not to 'evaluator'")
    if args.preset not in PRESET_NAMES:
        raise InputError(f"unknown --preset {args.preset!r}; choose one of {', '.join(PRESET_NAMES)}")


def build_model_config(args: argparse.Namespace) -> ModelConfig:
    """The model config that ``--preset``, ``--mode`` and the ablation switches describe."""
    if args.preset not in PRESET_NAMES:
        raise InputError(f"unknown --preset {args.preset!r}; choose one of {', '.join(PRESET_NAMES)}")
    if args.mode not in get_args(Mode):
        raise InputError(f"unknown --mode {args.mode!r}; choose one of {', '.join(get_args(Mode))}")
    config = ModelConfig.preset(args.preset, args.mode)
    changes: dict[str, object] = {}
    if args.no_l2g:
        changes["use_l2g"] = False
    if args.no_transition:
        changes["use_transition_module"] = False
    if args.trans_tokens is not None:
        if args.mode != "st2m" or args.no_transition:
            raise InputError("--trans-tokens needs the transition module (--mode st2m without --no-transition)")
        changes["num_trans_tokens"] = args.trans_tokens
    if args.lambda_trans is not None:
        changes["lambda_trans"] = args.lambda_trans
    if args.lambda_kl is not None:
        changes["lambda_kl"] = args.lambda_kl
    if args.prior_ratio is not None:
        changes["prior_ratio"] = args.prior_ratio
    if args.prior_path_scope is not None:
        changes["prior_path_scope"] = args.prior_path_scope
    if args.posterior_mirror is not None:
        changes["posterior_mirror_ratio"] = args.posterior_mirror
    if args.posterior_travel_scale is not None:
        changes["posterior_travel_scale"] = args.posterior_travel_scale
    if args.lambda_root_path is not None:
        changes["lambda_root_path"] = args.lambda_root_path
    if args.lambda_amplitude is not None:
        changes["lambda_amplitude"] = args.lambda_amplitude
    if args.amplitude_without_root_velocity:
        changes["amplitude_root_velocity"] = False
    if args.amplitude_root_weight is not None:
        changes["amplitude_root_weight"] = args.amplitude_root_weight
    if args.no_curriculum:
        changes["curriculum"] = False
    if args.curriculum_patience is not None:
        if args.no_curriculum:
            raise InputError("--curriculum-patience needs the curriculum (leave out --no-curriculum)")
        changes["curriculum_patience"] = args.curriculum_patience
    if args.feedback_gradient:
        changes["feedback_gradient"] = True
    if args.teacher_forcing is not None:
        changes["teacher_forcing_ratio"] = args.teacher_forcing
    if args.fusion_previous_words:
        if args.mode != "st2m" or args.no_l2g:
            raise InputError("--fusion-previous-words needs the L2G fusion (--mode st2m without --no-l2g)")
        changes["fusion_previous_words"] = True
    return dataclasses.replace(config, **changes)


def build_train_config(args: argparse.Namespace) -> StageTrainConfig:
    """The preset's training settings with the command line's overrides."""
    from seqmotion.modelio.pretrained import resolve_model_dir  # torch: only once training is asked for

    config = train_preset(args.stage, args.preset)
    changes: dict[str, object] = {"seed": args.seed, "device": args.device, "workers": args.workers}
    if args.max_steps is not None:
        changes["max_steps"] = args.max_steps
    if args.epochs is not None:
        changes["epochs"] = args.epochs
    for flag, stage, field, value in (
            ("--repeat-other-side", "generator", "other_side_repeats", args.repeat_other_side),
            ("--final-stage-sub-epochs", "generator", "final_stage_sub_epochs", args.final_stage_sub_epochs),
            ("--final-stage-average-from", "generator", "final_stage_average_from", args.final_stage_average_from),
            ("--max-sub-epochs", "generator", "max_sub_epochs", args.max_sub_epochs),
            ("--lambda-velocity", "decoder", "lambda_velocity", args.lambda_velocity),
            ("--generated-weight", "decoder", "generated_weight", args.generated_weight),
            ("--decoder-root-path", "decoder", "lambda_root_path", args.decoder_root_path),
            ("--ae-root-path", "autoencoder", "lambda_root_path", args.ae_root_path),
            ("--ae-root-path-from-step", "autoencoder", "root_path_from_step", args.ae_root_path_from_step),
            ("--ae-root-path-lr", "autoencoder", "root_path_lr", args.ae_root_path_lr)):
        if value is not None:
            if args.stage != stage:
                raise InputError(f"{flag} only applies to the {stage} stage")
            changes[field] = value
    if args.init_from is not None:
        if args.stage not in ("autoencoder", "generator"):
            raise InputError("--init-from only applies to the autoencoder and generator stages")
        changes["init_from"] = str(resolve_model_dir(args.init_from).resolve())
    return dataclasses.replace(config, **changes)


def canonical_command(args: argparse.Namespace) -> list[str]:
    """The command line that reproduces this run (recorded in ``train_<stage>.json``)."""
    command = ["seqmotion", "train", args.stage, "--data", str(args.data), "--preset", args.preset,
               "--out", str(args.out), "--seed", str(args.seed)]
    if args.stage == "evaluator":
        command += ["--word-features", args.word_features]
        if args.glove_dir is not None:
            command += ["--glove-dir", str(args.glove_dir)]
    else:
        command += ["--mode", args.mode]
    for flag, value in (("--max-steps", args.max_steps), ("--epochs", args.epochs), ("--threads", args.threads),
                        ("--trans-tokens", args.trans_tokens), ("--lambda-trans", args.lambda_trans),
                        ("--lambda-kl", args.lambda_kl), ("--prior-ratio", args.prior_ratio),
                        ("--prior-path-scope", args.prior_path_scope),
                        ("--posterior-mirror", args.posterior_mirror),
                        ("--posterior-travel-scale", args.posterior_travel_scale),
                        ("--lambda-root-path", args.lambda_root_path),
                        ("--lambda-amplitude", args.lambda_amplitude),
                        ("--amplitude-root-weight", args.amplitude_root_weight),
                        ("--teacher-forcing", args.teacher_forcing),
                        ("--repeat-other-side", args.repeat_other_side),
                        ("--lambda-velocity", args.lambda_velocity),
                        ("--generated-weight", args.generated_weight),
                        ("--decoder-root-path", args.decoder_root_path),
                        ("--ae-root-path", args.ae_root_path),
                        ("--ae-root-path-from-step", args.ae_root_path_from_step),
                        ("--ae-root-path-lr", args.ae_root_path_lr),
                        ("--final-stage-sub-epochs", args.final_stage_sub_epochs),
                        ("--curriculum-patience", args.curriculum_patience),
                        ("--final-stage-average-from", args.final_stage_average_from),
                        ("--max-sub-epochs", args.max_sub_epochs), ("--init-from", args.init_from)):
        if value is not None:
            command += [flag, str(value)]
    for folder in args.extra_data:
        command += ["--extra-data", str(folder)]
    for flag, on in (("--no-l2g", args.no_l2g), ("--no-transition", args.no_transition),
                     ("--no-curriculum", args.no_curriculum), ("--fusion-previous-words", args.fusion_previous_words),
                     ("--feedback-gradient", args.feedback_gradient),
                     ("--amplitude-without-root-velocity", args.amplitude_without_root_velocity)):
        if on:
            command.append(flag)
    return command


def run(args: argparse.Namespace) -> int:
    # The trainers pull in the model and torch.distributed; import them only when training.
    from seqmotion.devices import resolve_device
    from seqmotion.fileio import folder_lock, remove_stale_temporaries
    from seqmotion.training.autoencoder_trainer import train_autoencoder
    from seqmotion.training.decoder_trainer import train_decoder
    from seqmotion.training.distributed import setup_runtime, teardown_runtime
    from seqmotion.training.generator_trainer import train_generator
    from seqmotion.training.length_trainer import train_length

    if args.stage == "evaluator":
        _check_evaluator_options(args)
    model_config = None if args.stage == "evaluator" else build_model_config(args)
    train_config = build_train_config(args)
    if not args.data.is_dir():
        raise InputError(f"--data folder not found: {args.data}")
    resolve_device(args.device)  # a clear error for --device cuda without a GPU
    if args.threads is not None:
        import torch

        torch.set_num_threads(args.threads)
    if model_config is None:
        return _run_evaluator(args, train_config)
    trainers = {"autoencoder": train_autoencoder, "generator": train_generator, "decoder": train_decoder,
                "length": train_length}
    runtime = setup_runtime(args.device)
    # Under torchrun every rank writes its share into one folder: only a single process locks it.
    lock = folder_lock(args.out, f"train {args.stage}") if runtime.world_size == 1 else contextlib.nullcontext()
    try:
        with lock:
            if runtime.world_size == 1:
                # Holding the lock, temporary files in the folder are a killed run's half-writes.
                remove_stale_temporaries(args.out)
            result = trainers[args.stage](args.data, args.out, model_config, train_config, runtime=runtime,
                                          resume=args.resume, tensorboard=args.tensorboard,
                                          command=canonical_command(args), extra_data=args.extra_data)
    finally:
        teardown_runtime(runtime)
    if runtime.is_main:
        loss = result.metrics.get("val_loss")
        tail = f", val_loss {loss:.4f}" if loss is not None else ""
        print(f"{args.stage}: {result.steps} steps, {result.epochs} epochs, {result.wall_time_s:.0f} s "
              f"(stopped by {result.stop_reason}){tail} -> {result.weights}")
    return 0


def _run_evaluator(args: argparse.Namespace, train_config: StageTrainConfig) -> int:
    from seqmotion.evaluation.evaluator import EvaluatorConfig
    from seqmotion.evaluation.evaluator_trainer import train_evaluator
    from seqmotion.evaluation.word_features import build_word_features

    words = build_word_features(args.word_features, None if args.glove_dir is None else str(args.glove_dir))
    result = train_evaluator(args.data, args.out, EvaluatorConfig.preset(args.preset), train_config, words,
                             resume=args.resume, tensorboard=args.tensorboard, command=canonical_command(args))
    top1 = result.metrics.get("val_top1")
    tail = f", val in-batch top-1 {top1:.3f}" if top1 is not None else ""
    print(f"evaluator: {result.steps} steps, {result.epochs} epochs, {result.wall_time_s:.0f} s{tail} -> {args.out}")
    return 0
