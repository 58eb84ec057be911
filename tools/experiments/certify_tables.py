"""Rewrites a certification's tables from its committed per-policy JSON files, with a label.

    certify_tables.py CERTIFICATION_DIR LABEL

CERTIFICATION_DIR holds certify.py's <policy>.json files (baseline, textbook, best_constant when
certified with them, aeropilot_seed<S>_{final,best}); writes its headline.md (and its table.md
when the three fixed policies are there) as certify.py does, the learnt rows named LABEL (e.g. "default recipe distilled"), so that a
certification of other actors laid out as certify.py expects is not labelled the default recipe.
No policy is flown again.
"""
import json
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from certify import write_headline, write_table  # noqa: E402

FIXED = ("baseline", "textbook", "best_constant")


def order(path):
    name = path.stem
    if name in FIXED:
        return (0, FIXED.index(name), 0)
    seed, _, which = name[len("aeropilot_seed"):].partition("_")
    return (1, int(seed), ("final", "best").index(which))


def main(argv):
    directory, label = pathlib.Path(argv[1]), argv[2]
    files = sorted((p for p in directory.glob("*.json")
                    if p.stem in FIXED or p.stem.startswith("aeropilot_seed")), key=order)
    if not files:
        sys.exit(f"{directory}: no certify.py policy files")
    everything = {p.stem: json.loads(p.read_text()) for p in files}
    if all(name in everything for name in FIXED):  # else the table keeps rows flown elsewhere
        write_table(everything, directory / "table.md")
    bound = pathlib.Path(__file__).resolve().parents[2] / "docs/data/gain_fit_200.json"
    write_headline(everything, bound, directory / "headline.md", label=label)


if __name__ == "__main__":
    main(sys.argv)
