"""`walkover info`, `replay` and `recover`: what a recording holds, its rerun review, and salvage."""
from __future__ import annotations

import sys

from walkover.cli.common import EXIT_OK, UsageError, emit_json, serve_until_interrupted
from walkover.common.outputs import Output, plan_outputs


def cmd_info(a) -> int:
    from walkover.recording.mcap import recording_info

    info = recording_info(a.file)  # RecordingError is an InvalidArgument: main reports it as exit 2
    print(f"{info['file']}: gait {info['gait']}, walkover {info['version']}, recorded {info['wall_clock_start']}")
    print(f"  {info['steps']} steps, {info['duration_s']:.2f} s of simulation, {info['messages']} messages")
    for topic, n in sorted(info["topics"].items()):
        print(f"    {topic:22s} {n}")
    print(f"  robot: {info['robot'] + ' (biped walk)' if info['biped'] else info['robot_params']}")
    print(f"  attachments: {', '.join(info['attachments']) or 'none'}")
    if info["finished_run"]:
        print(f"  checks passed: {info['checks_passed']}")
    else:
        print("  no result record: the run did not finish (interrupted or killed)")
    if a.json:
        emit_json(info)
    return EXIT_OK


def _replay_biped(a, recs, sink, labels=None) -> int:
    """A biped's recorded walk, reviewed as `validate --rerun` reviews it live; two, side by side."""
    from walkover.recording.biped_review import BipedReview, biped_blueprint

    gaits = [r.gait() for r in recs]
    if len(recs) == 1:
        review, runs = BipedReview(sink, gaits[0], a.bind), [recs[0].biped_run()]
        review.walk(runs[0])
    else:
        names = [g.name for g in gaits]
        labels = list(labels or (names if len(set(names)) == len(names) else [f"run {i + 1}" for i in range(len(recs))]))
        roots, review, runs = [f"runs/{i + 1}" for i in range(len(recs))], None, []
        for gait, rec, root, label in zip(gaits, recs, roots, labels):
            one = BipedReview(sink, gait, a.bind, root=root, label=label, share=review,
                              layout=biped_blueprint(roots, labels) if review is None else None)
            runs.append(rec.biped_run())
            one.walk(runs[-1])
            review = review or one
    review.close()
    if a.save:
        what = " and ".join(f"{len(run.impacts)} steps, {len(run.t)} samples of {rec.robot}" for run, rec in zip(runs, recs))
        print(f"wrote {a.save} ({what}); open with: rerun {a.save}")
    else:
        serve_until_interrupted(review, " and ".join(a.files))
    return EXIT_OK


def cmd_replay(a) -> int:
    from walkover.recording.mcap import read_recording
    from walkover.recording.review import replay

    if bool(a.save) == bool(a.serve):
        raise UsageError("give exactly one of --save OUT.rrd or --serve")
    if a.save and not a.save.endswith(".rrd"):
        raise UsageError(f"--save {a.save}: the output must end in .rrd")
    if len(a.files) > 2:
        raise UsageError(f"replay takes one recording, or two to compare side by side ({len(a.files)} given)")
    labels = a.labels.split(",") if a.labels else None
    if labels is not None and (len(labels) != len(a.files) or not all(x.strip() for x in labels)):
        raise UsageError(f"--labels {a.labels!r}: give one non-empty label per recording, comma-separated "
                         f"({len(a.files)} recording(s))")
    if a.save:
        for note in plan_outputs([Output("--save", a.save, "rrd")], inputs=a.files, force=a.force):
            print(note, file=sys.stderr)
    recs = [read_recording(f) for f in a.files]
    sink = f"save:{a.save}" if a.save else "serve"
    if any(r.biped for r in recs):
        if not all(r.biped for r in recs):
            raise UsageError("one recording is a biped's walk and one the walkover's run: compare two of a kind")
        return _replay_biped(a, recs, sink, labels)
    review = replay(recs if len(recs) > 1 else recs[0], sink, bind=a.bind, labels=labels)
    if a.save:
        what = " and ".join(f"{len(r.impacts)} steps, {len(r.samples['t'])} samples" for r in recs)
        print(f"wrote {a.save} ({what}); open with: rerun {a.save}")
    else:
        serve_until_interrupted(review, " and ".join(a.files))
    return EXIT_OK


def cmd_recover(a) -> int:
    from walkover.recording.salvage import recover

    out = recover(a.file, a.output, force=a.force)
    for note in out["notes"]:
        print(note, file=sys.stderr)
    state = "was already complete" if out["source_was_complete"] else "had a torn end"
    print(f"wrote {a.output}: {out['messages']} messages on {out['channels']} channels, {out['metadata']} metadata "
          f"records, {out['attachments']} attachments (the source {state})")
    return EXIT_OK


def cmd_layout(a) -> int:
    from importlib import resources

    from walkover.common.files import write_atomic

    for note in plan_outputs([Output("-o", a.output, "layout")], force=a.force):
        print(note, file=sys.stderr)
    write_atomic(a.output, resources.files("walkover.recording").joinpath("foxglove-layout.json").read_text())
    print(f"wrote {a.output}: in Foxglove, Layouts > Import from file, then open any walkover .mcap")
    return EXIT_OK


def add_parser(sub) -> None:
    i = sub.add_parser("info", help="what is in a recording (from its summary, without reading it all)")
    i.add_argument("file", help="an MCAP recording")
    i.add_argument("--json", action="store_true", help="print the summary as JSON on the last line")
    i.set_defaults(func=cmd_info)
    r = sub.add_parser("replay", help="review a recording in rerun, from the MCAP alone (two: side by side)")
    r.add_argument("files", nargs="+", metavar="file",
                   help="an MCAP recording; give two to compare them (e.g. J1 vs J2, or pinned vs frictional)")
    r.add_argument("--labels", default=None, help="names for the runs compared, comma-separated (default: gait names)")
    r.add_argument("--save", default=None, help="write a .rrd file with the review layout")
    r.add_argument("--serve", action="store_true", help="serve it to a rerun viewer (gRPC and web viewer) until Ctrl-C")
    r.add_argument("--bind", default="127.0.0.1",
                   help="address --serve listens on (default 127.0.0.1, this machine only; 0.0.0.0 opens it to the "
                        "network)")
    r.add_argument("--force", action="store_true", help="replace an existing --save file even if it is not a .rrd")
    r.set_defaults(func=cmd_replay)
    rc = sub.add_parser("recover", help="salvage a recording whose writer was killed (no footer)")
    rc.add_argument("file", help="the broken MCAP file")
    rc.add_argument("-o", "--output", required=True, help="the salvaged MCAP file to write")
    rc.add_argument("--force", action="store_true", help="replace an existing -o file even if it is not a recording")
    rc.set_defaults(func=cmd_recover)
    fl = sub.add_parser("foxglove-layout", help="write the Foxglove layout for walkover recordings",
                        description="A 3D panel with the URDF on /robot_description driven by /tf, plots of the "
                                    "state, forces and torque and the phase portrait, the impacts and the log.")
    fl.add_argument("-o", "--output", required=True, help="the layout file to write (JSON)")
    fl.add_argument("--force", action="store_true", help="replace an existing -o file even if it is not a layout")
    fl.set_defaults(func=cmd_layout)
