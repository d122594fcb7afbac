"""The gallery: reproduces the source's Figs. 4.2, 4.4, 4.10, 4.14, 4.15,
4.16 and 4.17 (with 4.18) from the public package, writes each as
``fig_4_XX.png`` and a README.md — the source's caption (per
docs/MODEL.md §10), what ours shows with the numbers read from the runs,
and where ours differs — into OUT_DIR (default: docs/gallery, the committed
gallery). Re-running refreshes every image and number.

    python python/examples/gallery/run_all.py [OUT_DIR]

Exits non-zero when a figure fails or an image is missing or over 300 kB.
Takes about a minute at the default sizes on 2 cores (every scene at its
built-in size; CI runs it).
"""

import importlib
import os
import shutil
import sys
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _gallery import MAX_BYTES, MINUTES_PER_UNIT, environ_work, out_dir  # noqa: E402

import monolayer  # noqa: E402

#: The figure scripts, in the source's order.
FIGURES = ["fig_4_02", "fig_4_04", "fig_4_10", "fig_4_14", "fig_4_15", "fig_4_16", "fig_4_17"]

HEADER = """# Gallery: the source's figures reproduced

Written by `python python/examples/gallery/run_all.py` (one script per figure
in [python/examples/gallery/](../../python/examples/gallery/), the public
Python package and matplotlib only; CI runs it). Every number below is read
from the runs by the scripts, so re-running the driver refreshes the images
and this page together. We do not have the source's figures: each section
states what the source shows as docs/MODEL.md §10 describes it, what ours
shows, and where ours differs — failed variants are drawn up to their last
converged step and named, never left out.

Time: the wound scene's unit T is read as {minutes:g} min (docs/SCENES.md:
"the source's wound scene reads it as minutes"; docs/MODEL.md §12.4: the
source does not give Δt), the stress relaxation's as 1 s. Every scene runs
at its built-in size; nothing is cut for time. This page was generated with
monolayer {version}; the {count} figures took {seconds:.0f} s of wall time.

{contents}
"""


def main(argv):
    out = out_dir(argv)
    out.mkdir(parents=True, exist_ok=True)
    work = environ_work()
    started = time.monotonic()
    sections, failures = [], []
    for name in FIGURES:
        t0 = time.monotonic()
        try:
            module = importlib.import_module(name)
            section = module.make(out, work)
        except Exception as e:  # a figure that fails is reported, the rest still run
            traceback.print_exc()
            failures.append(f"{name}: {type(e).__name__}: {e}")
            continue
        image = out / section.image
        if not image.is_file():
            failures.append(f"{name}: {image} was not written")
        elif image.stat().st_size > MAX_BYTES:
            failures.append(f"{name}: {image} is {image.stat().st_size} bytes, over {MAX_BYTES}")
        sections.append(section)
        print(f"run_all: {section.image} in {time.monotonic() - t0:.1f} s", flush=True)
    seconds = time.monotonic() - started
    contents = "\n".join(f"* [Fig. {s.figure} — {s.title}](#{anchor(s)})" for s in sections)
    text = HEADER.format(minutes=MINUTES_PER_UNIT, version=monolayer.__version__, count=len(sections),
                         seconds=seconds, contents=contents)
    (out / "README.md").write_text(text + "\n" + "\n".join(s.markdown() for s in sections))
    if "GALLERY_WORK" not in os.environ:  # our own scratch folder
        shutil.rmtree(work, ignore_errors=True)
    expected = {f"{name}.png" for name in FIGURES}
    missing = sorted(f for f in expected if not (out / f).is_file())
    if missing:
        failures.append(f"missing images: {', '.join(missing)}")
    print(f"run_all: {len(sections)} of {len(FIGURES)} figures and README.md in {out} in {seconds:.1f} s")
    if failures:
        print("run_all: FAILED:\n  " + "\n  ".join(failures), file=sys.stderr)
        return 1
    return 0


def anchor(section):
    """GitHub's anchor of the section's heading."""
    heading = f"fig. {section.figure} — {section.title}".lower()
    return "".join(c for c in heading.replace(" ", "-") if c.isalnum() or c in "-_")


if __name__ == "__main__":
    sys.exit(main(sys.argv))
