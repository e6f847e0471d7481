#!/usr/bin/python3
"""NYU40 labels for Sweet Home 3D's furniture catalogues, as ScanNet would label each model.

    /usr/bin/python3 models/tools/label_furniture.py            # rewrites src/sim/furniture_labels.inc
    /usr/bin/python3 models/tools/label_furniture.py --check    # exit 1 if the table is out of date

Reads the catalogues where Debian installs them (sweethome3d's sweethome3d.jar and
sweethome3d-furniture's *.sh3f) and ScanNet's scannetv2-labels.combined.tsv (raw category ->
NYU40 id). A model's name is matched against the raw categories: the longest one that occurs in
it as whole words wins ("Office chair" -> "office chair" -> 5 chair), then OVERRIDES, where
ScanNet's own annotators would have chosen otherwise or a Sweet Home 3D name misleads.
Outdoor, vehicle, character and staircase models are left out; so are doors and windows, which
the simulator cuts into its walls itself. Indoor models that match nothing are "otherprop" (40),
which the losses ignore, as on ScanNet: they are the clutter.
"""

from __future__ import annotations

import argparse
import glob
import os
import re
import sys
import zipfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TSV = os.path.join(os.path.dirname(ROOT), "shared", "data", "scannet_scene0000", "meta",
                   "scannetv2-labels.combined.tsv")
CATALOGUES = ["/usr/share/sweethome3d/sweethome3d.jar"] + sorted(glob.glob("/usr/share/sweethome3d/furniture/*.sh3f"))
OUT = os.path.join(ROOT, "src", "sim", "furniture_labels.inc")

SKIPPED_CATEGORIES = {"Exterior", "Vehicles", "Characters", "Staircases", "Doors and windows", "Miscellaneous exterior"}

# Name word -> raw category, where the name alone would mislead or ScanNet's tsv has no entry.
OVERRIDES = [
    (r"\blamps?\b|\blights?\b|\bchandelier\b", "lamp"),
    (r"\bfan\b|\bbat\b|\bknife\b|\bglass\b(?! (door|table))", "otherprop"),
    (r"\bshower curtain\b", "shower curtain"),
    (r"\bbedside\b|\bnight ?(table|stand)\b", "nightstand"),
    (r"\bbunk\b", "bunk bed"),
    (r"\bcorner sofa\b|\bsofa\b|\bcouch\b|\bsettee\b|\bloveseat\b", "sofa"),
    (r"\barmchair\b|\bfauteuil\b", "armchair"),
    (r"\bstool\b", "stool"),
    (r"\bbookcase\b|\bbook ?shelf\b|\bbookshelves\b", "bookshelf"),
    (r"\bwardrobe\b|\bclothes closet\b", "wardrobe"),
    (r"\bfridge\b|\brefrigerator\b", "refrigerator"),
    (r"\bwash ?basin\b|\bbasin\b|\bsink\b", "sink"),
    (r"\bbath ?tub\b|\bbath\b", "bathtub"),
    (r"\bwc\b|\btoilet\b(?! paper)", "toilet"),
    (r"\btoilet paper\b", "toilet paper"),
    (r"\bdesk\b", "desk"),
    (r"\bbuffet\b|\bsideboard\b|\bchest\b|\bdrawers\b|\bcupboard\b", "cabinet"),
    (r"\bblinds?\b", "blinds"),
    (r"\bshower\b", "shower"),
]
# Where a model is ("Wall socket", "Floor uplight"), not what it is.
POSITION_WORDS = {"wall", "floor", "ceiling"}
# Raw categories that are the benchmark's own spellings: a table of the NYU40 ids we rely on
# even without the tsv (checked against it by --check when it is there).
NYU40_NAMES = {1: "wall", 2: "floor", 3: "cabinet", 4: "bed", 5: "chair", 6: "sofa", 7: "table", 8: "door",
               9: "window", 10: "bookshelf", 11: "picture", 12: "counter", 14: "desk", 16: "curtain",
               24: "refrigerator", 28: "shower curtain", 33: "toilet", 34: "sink", 36: "bathtub",
               39: "otherfurniture", 40: "otherprop"}


def java_properties(text: str) -> dict[str, str]:
    out: dict[str, str] = {}
    logical = ""
    for line in text.splitlines():
        line = line.lstrip()
        if not logical and (not line or line[0] in "#!"):
            continue
        if line.endswith("\\") and not line.endswith("\\\\"):
            logical += line[:-1]
            continue
        logical += line
        m = re.match(r"((?:[^=:\s\\]|\\.)+)\s*[=:\s]\s*(.*)$", logical)
        logical = ""
        if not m:
            continue
        value = re.sub(r"\\u([0-9a-fA-F]{4})", lambda u: chr(int(u.group(1), 16)), m.group(2))
        out[m.group(1)] = value.replace("\\", "")
    return out


def entries(path: str):
    with zipfile.ZipFile(path) as z:
        names = [n for n in z.namelist() if n.endswith("FurnitureCatalog.properties")]
        for name in names:
            props = java_properties(z.read(name).decode("latin-1"))
            i = 1
            while f"id#{i}" in props or f"name#{i}" in props:
                yield {k: props.get(f"{k}#{i}", "") for k in ("id", "name", "category", "model", "doorOrWindow")}
                i += 1


def read_tsv(path: str) -> dict[str, int]:
    table = {}
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split("\t")
        raw, nyu = header.index("raw_category"), header.index("nyu40id")
        for line in f:
            cols = line.rstrip("\n").split("\t")
            if len(cols) > nyu and cols[nyu].isdigit():
                table.setdefault(cols[raw].lower(), int(cols[nyu]))
    return table


def label(name: str, tsv: dict[str, int]) -> tuple[str, int]:
    lower = name.lower().replace("_", " ").replace("-", " ")
    for pattern, raw in OVERRIDES:
        if re.search(pattern, lower):
            return raw, tsv.get(raw, {"nightstand": 32, "bookshelf": 10, "shower": 38}.get(raw, 40))
    best = ""
    for raw in tsv:
        if raw in POSITION_WORDS:
            continue
        if len(raw) > len(best) and re.search(r"\b" + re.escape(raw) + r"s?\b", lower):
            best = raw
    return (best, tsv[best]) if best else ("otherprop", 40)


def table(tsv: dict[str, int]) -> str:
    rows = []
    for path in CATALOGUES:
        for e in entries(path):
            if e["category"] in SKIPPED_CATEGORIES or e["doorOrWindow"] == "true" or not e["model"].lower().endswith(".obj"):
                continue
            raw, nyu = label(e["name"], tsv)
            rows.append((os.path.basename(path), e["id"] or e["name"], nyu, raw, e["name"]))
    lines = ["// Generated by models/tools/label_furniture.py from Sweet Home 3D's catalogues and ScanNet's",
             "// scannetv2-labels.combined.tsv: {catalogue file, model id, NYU40 id, ScanNet raw category}.",
             "// The model's English name follows as a comment. Do not edit: rerun the script."]
    for f, i, nyu, raw, name in rows:
        esc = lambda s: s.replace("\\", "\\\\").replace('"', '\\"')
        lines.append(f'{{"{esc(f)}", "{esc(i)}", {nyu}, "{esc(raw)}"}},  // {name.encode("ascii", "replace").decode()}')
    return "\n".join(lines) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--check", action="store_true", help="compare with the committed table instead of writing it")
    p.add_argument("--tsv", default=TSV)
    a = p.parse_args()
    missing = [c for c in CATALOGUES[:1] if not os.path.exists(c)] or ([] if CATALOGUES[1:] else ["furniture/*.sh3f"])
    if missing:
        print(f"label_furniture: {', '.join(missing)} missing: install sweethome3d and sweethome3d-furniture "
              "(scripts/install-deps.sh)", file=sys.stderr)
        return 2
    if not os.path.exists(a.tsv):
        # CI has the shared data: there a missing table is a failure, not a skip.
        ci = os.environ.get("CI") == "true"
        print(f"label_furniture: {'error' if ci else 'skipped'}: ScanNet's label table {a.tsv} is not there "
              "(the shared data folder beside the checkout)", file=sys.stderr)
        return 1 if ci else 77
    tsv = read_tsv(a.tsv)
    for nyu, name in NYU40_NAMES.items():
        if nyu not in (40,) and tsv.get(name) not in (None, nyu):
            print(f"label_furniture: tsv maps {name!r} to {tsv.get(name)}, expected {nyu}", file=sys.stderr)
            return 1
    text = table(tsv)
    if a.check:
        with open(OUT, encoding="utf-8") as f:
            if f.read() != text:
                print(f"label_furniture: {OUT} is out of date: rerun models/tools/label_furniture.py", file=sys.stderr)
                return 1
        print(f"label_furniture: {OUT} matches the catalogues and the tsv ({text.count(chr(10)) - 3} models)")
        return 0
    with open(OUT, "w", encoding="utf-8") as f:
        f.write(text)
    print(f"label_furniture: wrote {OUT} ({text.count(chr(10)) - 3} models)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
