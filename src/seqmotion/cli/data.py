"""``seqmotion data``: build the built-in sequential corpus (``synth``) and look at it (``preview``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from seqmotion.cli.options import add_joint_map, add_output, add_seed, add_workers, positive_int

# The generator and the renderer are imported when a data command runs, not when the parser
# is built: every other command's parser is built too, and should not pay for (or break on)
# the corpus generator.


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "data",
        help="generate the built-in sequential text-motion corpus, or preview a corpus",
        description="Generate the built-in sequential text-motion corpus (synth) or draw a few of its "
        "sequences with their texts (preview).",
    )
    actions = parser.add_subparsers(dest="data_command", metavar="ACTION", required=True)

    synth = actions.add_parser(
        "synth",
        help="generate the corpus into a folder",
        description="Generate the built-in corpus: sequential layout with train/val/test splits, a "
        "HumanML3D-layout copy of every segment, Mean/Std of the train split and manifest.json. "
        "The same seed and preset give byte-identical files whatever --workers is.",
    )
    add_output(synth, "folder", help_text="folder to write the corpus into (new or empty)")
    synth.add_argument("--preset", default="default",
                       help="corpus size: default (~5,400 sequences, ~20 h) or tiny (~40 sequences, for tests)")
    add_seed(synth)
    add_workers(synth)

    preview = actions.add_parser(
        "preview",
        help="draw random sequences of a corpus as MP4 and PNG",
        description="Draw a few random sequences of a corpus as stick-figure MP4s and PNG contact "
        "sheets, captioned with their texts.",
    )
    preview.add_argument("corpus", type=Path, metavar="DIR", help="corpus folder (written by 'data synth')")
    preview.add_argument("--num", type=positive_int, default=3, help="number of sequences (default 3)")
    add_seed(preview)
    add_output(preview, "folder", required=False, help_text="folder for the drawings (default: DIR/preview)")
    mocap = actions.add_parser(
        "import-bvh",
        help="import BVH motion capture as a HumanML3D-layout training set",
        description="Retarget every BVH file (named, or found in the named folders) onto the SMPL 22 joints at "
        "20 fps and write a HumanML3D-layout folder: new_joints/, new_joint_vecs/, texts/ (captions from the "
        "file names), train/val/test splits and Mean/Std of the train clips.",
    )
    mocap.add_argument("inputs", nargs="+", metavar="FILE_OR_DIR", help="BVH files or folders of them")
    add_output(mocap, "folder", help_text="new folder to write the training set into")
    mocap.add_argument("--sequences", type=positive_int, default=None, metavar="K",
                       help="write a sequential training set instead: consecutive clips of one group (see "
                       "--group-by) joined K at a time into continuous sequences, adjacent texts as pairs")
    mocap.add_argument("--group-by", default="dataset,style", metavar="FIELDS",
                       help="with --sequences: the file-name label fields whose clips may be joined "
                       "(default dataset,style)")
    mocap.add_argument("--labels-from-filename", default=None, metavar="PATTERN",
                       help="regular expression with named groups matched against each file name (without "
                       "extension), or 'bandai' for dataset-<n>_<content>_<style>_<take>")
    mocap.add_argument("--text", default="a person {action} in {a_style} way", metavar="TEMPLATE",
                       help="caption template over the pattern's groups; {action} is the content as a verb phrase, "
                       "{a_style} the style with its article (default: 'a person {action} in {a_style} way')")
    add_joint_map(mocap)
    add_seed(mocap)

    realism = actions.add_parser(
        "realism",
        help="compare a corpus with real motion capture: gait, secondary motion, pose, coverage",
        description="Measure a labelled corpus against real motion capture and write realism.md (each statistic "
        "with the real value, the corpus's and their ratio) and PNGs (a walk's speed over time, joint-speed "
        "histograms, side-by-side contact sheets) into --out.",
    )
    realism.add_argument("corpus", type=Path, metavar="CORPUS", help="labelled corpus folder (written by 'data synth')")
    realism.add_argument("--reference", type=Path, required=True, metavar="REAL_DIR",
                         help="real clips: joints/*.npy (or new_joints/*.npy) with an index.json of "
                         "{name, content} records (the Bandai reference folder, or a 'data import-bvh' output)")
    add_output(realism, "folder", help_text="folder for realism.md and the PNGs")
    realism.add_argument("--model", default=None, metavar="MODEL",
                         help="also measure this model folder's autoencoder on real and corpus clips")
    realism.add_argument("--max-sequences", type=positive_int, default=400, metavar="N",
                         help="corpus test sequences read (default 400)")
    add_seed(realism)

    vocabulary = actions.add_parser(
        "vocabulary",
        help="write a model folder's list of actions and example phrasings (the unknown-text check)",
        description="Collect up to --per-action distinct training captions of every action family and "
        "referential kind of a labelled corpus into MODEL/vocabulary.json, which `seqmotion actions` lists "
        "and generation uses to warn about texts unlike anything the model was trained on.",
    )
    vocabulary.add_argument("corpus", type=Path, metavar="DIR", help="labelled corpus folder (written by 'data synth')")
    vocabulary.add_argument("--model", type=Path, required=True, metavar="MODEL", help="model folder to write into")
    vocabulary.add_argument("--per-action", type=positive_int, default=100, metavar="N",
                            help="example captions per action (default 100)")
    add_seed(vocabulary)
    parser.set_defaults(func=run)


def _write_vocabulary(args: argparse.Namespace) -> int:
    from seqmotion.data import load_sequential
    from seqmotion.errors import InputError
    from seqmotion.model.text_encoders import MiniLMEncoder
    from seqmotion.pipeline.vocabulary import build_vocabulary

    if not args.model.is_dir():
        raise InputError(f"model folder not found: {args.model}")
    captions = []
    for sample in load_sequential(args.corpus, "train"):
        for segment in sample.segments:
            if segment.label is None:
                raise InputError(f"{args.corpus} has no structured labels (sample {sample.name}); the vocabulary "
                                 "needs the built-in corpus")
            action = segment.label.get("reference") or segment.label["family"]
            captions.append((str(action), segment.caption.text))
    encoder = MiniLMEncoder()
    vocabulary = build_vocabulary(captions, examples_per_action=args.per_action, seed=args.seed)
    vocabulary = vocabulary.with_embeddings(lambda texts: encoder.encode_sentences(list(texts)).numpy(),
                                            MiniLMEncoder.identifier)
    path = vocabulary.save(args.model)
    print(f"{path}: {len(vocabulary.actions)} actions, {sum(map(len, vocabulary.examples.values()))} examples")
    return 0


def _import_bvh(args: argparse.Namespace) -> int:
    from seqmotion.data.bvh_import import JointMap
    from seqmotion.data.mocap_import import import_bvh_folder, import_bvh_sequences

    joint_map = None if args.joint_map is None else JointMap.from_file(args.joint_map)
    if args.sequences is not None:
        report = import_bvh_sequences(args.inputs, args.out, args.sequences,
                                      tuple(f.strip() for f in args.group_by.split(",") if f.strip()),
                                      labels_pattern=args.labels_from_filename, text=args.text,
                                      joint_map=joint_map, seed=args.seed)
        splits = ", ".join(f"{k} {v}" for k, v in report.per_split.items())
        print(f"{args.out}: {report.clips} clips in sequences of {args.sequences}, "
              f"{report.frames / 20 / 60:.1f} min at 20 fps (sequences: {splits})")
        return 0
    report = import_bvh_folder(args.inputs, args.out, labels_pattern=args.labels_from_filename, text=args.text,
                               joint_map=joint_map, seed=args.seed)
    splits = ", ".join(f"{k} {v}" for k, v in report.per_split.items())
    print(f"{args.out}: {report.clips} clips, {report.frames / 20 / 60:.1f} min at 20 fps ({splits})")
    return 0


def _realism(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from seqmotion.data import load_sequential
    from seqmotion.errors import InputError
    from seqmotion.evaluation.realism import (
        autoencoder_rows,
        format_report,
        group_corpus,
        group_reference,
        realism_report,
        standing_pose_by_joint,
    )
    from seqmotion.fileio import load_npy, write_text
    from seqmotion.render.realism_plots import plot_joint_speeds, plot_walk_speed, side_by_side_sheet

    index_path = args.reference / "index.json"
    folder = next((args.reference / d for d in ("joints", "new_joints") if (args.reference / d).is_dir()), None)
    if not index_path.is_file() or folder is None:
        raise InputError(f"{args.reference} needs index.json and a joints/ (or new_joints/) folder")
    try:
        records = json.loads(index_path.read_text(encoding="utf-8"))
        contents = {str(r["name"]): str(r.get("content", "")) for r in records}
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, TypeError, KeyError) as exc:
        raise InputError(f"{index_path} must be a JSON list of {{name, content}} records: {exc}") from None
    clips = {name: load_npy(folder / f"{name}.npy").astype(np.float64) for name in contents
             if (folder / f"{name}.npy").is_file()}
    if not clips:
        raise InputError(f"no clips of {index_path} found in {folder}")
    reference = group_reference(clips, contents)
    corpus = group_corpus(load_sequential(args.corpus, "test")[: args.max_sequences])
    rows = realism_report(reference, corpus, seed=args.seed)
    if args.model is not None:
        import torch

        from seqmotion.model import ModelConfig
        from seqmotion.model.autoencoder import MotionAutoencoder
        from seqmotion.modelio import pretrained
        from seqmotion.modelio.checkpoint import load_weights
        from seqmotion.pipeline import SequentialMotionPipeline

        folder = pretrained.resolve_model_dir(args.model)
        if (folder / pretrained.GENERATOR_FILE).is_file():
            # A whole model: the autoencoder generation decodes with (its refined decoder, if any).
            pipe = SequentialMotionPipeline.from_pretrained(folder, device="cpu")
            autoencoder, normalizer = pipe.model.autoencoder, pipe.normalizer
        else:
            # A folder with only the autoencoder stage trained yet: measure that autoencoder.
            autoencoder = MotionAutoencoder(ModelConfig.load(folder / pretrained.MODEL_CONFIG_FILE))
            autoencoder.load_state_dict(load_weights(folder / pretrained.AUTOENCODER_FILE))
            autoencoder.eval()
            normalizer = pretrained.load_normalizer(folder)

        def encode_decode(features: np.ndarray) -> np.ndarray:
            x = torch.tensor(normalizer.normalize(features), dtype=torch.float32)[None]
            with torch.no_grad():
                y = autoencoder.decode(autoencoder.encode(x, apply_dropout=False))[0].numpy()
            return normalizer.denormalize(y)

        real_clips = [c for group in ("walk", "wave", "raise") for c in reference[group]]
        corpus_clips = [c for group in ("walk", "wave", "raise") for c in corpus[group]]
        rows += autoencoder_rows(real_clips, corpus_clips, encode_decode)
    args.out.mkdir(parents=True, exist_ok=True)
    report = format_report(rows)
    pictures = []
    if reference["walk"] and corpus["walk"]:
        pictures += [plot_walk_speed(reference["walk"][0], corpus["walk"][0], args.out / "walk_speed.png"),
                     plot_joint_speeds(reference["walk"], corpus["walk"], args.out / "joint_speeds.png"),
                     side_by_side_sheet(reference["walk"][0], corpus["walk"][0], args.out / "contact_sheet.png")]
    counts = ", ".join(f"{g}: {len(reference[g])} real / {len(corpus[g])} corpus" for g in reference)
    by_joint = ""
    if reference["stand"] and corpus["stand"]:
        by_joint = ("## Standing pose by joint\n\nBody frame (pelvis at the origin, facing +Z), the reference "
                    "retargeted onto the corpus's skeleton, largest difference first.\n\n"
                    f"{standing_pose_by_joint(reference['stand'], corpus['stand'])}\n\n")
    write_text(args.out / "realism.md", f"# Realism: {args.corpus} against {args.reference}\n\nClips ({counts}).\n\n"
               f"{report}\n\n{by_joint}" + "".join(f"![{p.stem}]({p.name})\n" for p in pictures))
    print(report)
    return 0


def run(args: argparse.Namespace) -> int:
    if args.data_command == "realism":
        return _realism(args)
    if args.data_command == "vocabulary":
        return _write_vocabulary(args)
    if args.data_command == "import-bvh":
        return _import_bvh(args)
    if args.data_command == "synth":
        from seqmotion.fileio import folder_lock
        from seqmotion.synth.corpus import synthesize

        with folder_lock(args.out, "data synth"):
            manifest = synthesize(args.out, preset=args.preset, seed=args.seed, workers=args.workers)
        counts, duration = manifest["counts"], manifest["duration"]
        print(f"{args.out}: {counts['sequences']} sequences, {counts['segments']} segments, "
              f"{duration['hours']:.2f} h, vocabulary {manifest['text']['vocabulary_size']} words")
        return 0
    from seqmotion.synth.preview import preview_corpus

    out = args.out if args.out is not None else args.corpus / "preview"
    for sample, paths in preview_corpus(args.corpus, out, num=args.num, seed=args.seed):
        print(f"{sample.name}: " + "  ".join(str(p) for p in paths))
        for k, caption in enumerate(sample.captions):
            print(f"  [{k}] {caption.text}")
    return 0
