"""``camplan distribution`` served from the build kept from an earlier run
(:mod:`camplan.core.logs.buildcache`): without numpy, the commands or the logs."""

from __future__ import annotations


def serve(args, out, err) -> bool:
    """Serve ``camplan distribution``'s build from its record when there is one: write the
    output, print what the build printed; True when served. Otherwise the key is left on
    ``args`` (``args.build_key``) for the build to keep its result under."""
    from camplan.core.cli.args import jobs_option
    from camplan.core.logs.buildcache import BuildCache, build_key
    from camplan.core.logs.cachehome import sample_cache_max_bytes

    # checked as the build checks them, though a served one reads nothing
    jobs_option(args.jobs)
    if not args.no_cache:
        sample_cache_max_bytes()
    key = build_key(args)
    args.build_key = key
    if key is None:
        return False
    found = BuildCache().get(key)
    if found is None:
        return False
    head, payload = found
    from camplan.core._io import atomic_write_files

    atomic_write_files([(args.out, payload)])
    tty = hasattr(err, "isatty") and err.isatty()
    if not args.quiet and not tty:
        for path, messages in head["read"]:
            err.write(f"read {path}: {messages} messages (the distribution kept from an "
                      "earlier build: its inputs have not changed)\n")  # fmt: skip
    say(args, out, err, head["warnings"], head["doc"])
    return True


def say(args, out, err, warnings: list, shown: dict) -> None:
    """What ``camplan distribution`` says once its output is written: the warnings on
    stderr, then the summary (``shown``, with where the output went) on stdout."""
    from camplan.core._io import strict_json
    from camplan.core.cli.reports import distribution_text

    for w in warnings:
        err.write(f"camplan: warning: {w}\n")
    doc = {"out": args.out, **shown}
    out.write(strict_json(doc) + "\n" if args.json else distribution_text(doc, len(args.logs)))
