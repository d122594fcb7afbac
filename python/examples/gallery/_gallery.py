"""What the gallery's figure scripts share: where the images go, one way to
run a scene that keeps a failed run's steps (a failed variant is drawn up to
its last converged step and labelled, never dropped), the figure's saving
(PNG under 300 kB) and the README section each script returns.

Only the public package (``monolayer.run``, ``monolayer.open``,
``monolayer.plot``) and matplotlib are used.
"""

import os
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

import monolayer  # noqa: E402

#: The gallery's folder in the repository: the committed images and README.
DOCS = Path(__file__).resolve().parents[3] / "docs" / "gallery"

#: The largest image the gallery commits (bytes).
MAX_BYTES = 300_000

#: The resolution of the images (dots per inch).
DPI = 110

#: The minutes one time unit T of the wound scene stands for: docs/SCENES.md
#: ("the source's wound scene reads it as minutes", from
#: src/scene_file/keys.rs); docs/MODEL.md §12.4 notes the source does not
#: give Δt, so this is the code's reading, not a number of the source.
MINUTES_PER_UNIT = 1.0


@dataclass
class Outcome:
    """A run, finished or failed: ``series`` (a DataFrame of the steps it
    completed), ``summary`` (``None`` when it failed), ``failed_at`` (the
    step it stopped at, else ``None``), ``cause`` (the error's message),
    ``frames`` (``{step: Frame}`` of the steps asked for, complete runs
    only) and ``label``."""

    label: str
    series: object
    summary: dict = None
    failed_at: int = None
    cause: str = None
    frames: dict = field(default_factory=dict)

    @property
    def failed(self):
        return self.failed_at is not None

    def legend(self):
        """The label, with "failed at step N" when it failed."""
        return f"{self.label} (failed at step {self.failed_at})" if self.failed else self.label


def attempt(scene, work, label, overrides=None, frames=None, folder=None):
    """Runs ``scene`` with ``overrides`` into the folder ``work / folder``
    (default: the label)
    (ParaView frames only at the last step), and returns its
    :class:`Outcome`; a run that fails (:class:`monolayer.RunError`) is
    read back with ``monolayer.open`` — the steps it completed — and
    returned with the step and cause, not raised."""
    name = folder or label
    folder = Path(work) / "".join(c if c.isalnum() or c in "-._" else "_" for c in name)
    try:
        r = monolayer.run(
            scene,
            out=folder,
            overrides=overrides,
            progress=False,
            frames=frames,
            force=True,
            frames_every=100_000,
        )
    except monolayer.RunError as e:
        opened = monolayer.open(folder)
        step = e.step if e.step is not None else opened.failed_at_step
        return Outcome(label, opened.series, None, step, str(e).splitlines()[0])
    return Outcome(label, r.series, r.summary, frames={f.step: f for f in r.frames})


def column(series, name):
    """Column ``name`` of a series as a float array (NaN where empty)."""
    return np.asarray(series[name], dtype=float)


def save(fig, path, dpi=DPI):
    """Saves ``fig`` as the PNG ``path`` at ``dpi`` (no time stamp, so that
    an unchanged figure is an unchanged file) and checks its size."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, metadata={"Software": None})
    import matplotlib.pyplot as plt

    plt.close(fig)
    size = path.stat().st_size
    if size > MAX_BYTES:
        # many colours (tissues: a colour per cell and bar, antialiased
        # hatching): an octree palette of 256 colours, undithered, keeps the
        # colour bars smooth at a third of the bytes
        from PIL import Image

        with Image.open(path) as image:
            paletted = image.convert("RGB").quantize(256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        paletted.save(path, optimize=True)
        size = path.stat().st_size
    if size > MAX_BYTES:
        raise RuntimeError(f"{path}: {size} bytes, over the gallery's {MAX_BYTES}: lower its dpi")
    return path


@dataclass
class Section:
    """One figure's section of docs/gallery/README.md: ``figure``
    ("4.14"), ``title``, ``image`` (its file name), ``source`` (what the
    source shows, per docs/MODEL.md §10), ``ours`` (what our run shows,
    numbers from the run), ``differs`` (where ours differs) and ``runs``
    (the scenes and keys run)."""

    figure: str
    title: str
    image: str
    source: str
    ours: str
    differs: str
    runs: str

    def markdown(self):
        return "\n".join(
            [
                f"## Fig. {self.figure} — {self.title}",
                "",
                f"![Fig. {self.figure}: {self.title}]({self.image})",
                "",
                f"**The source** (docs/MODEL.md §10): {self.source}",
                "",
                f"**Ours:** {self.ours}",
                "",
                f"**Where ours differs:** {self.differs}",
                "",
                f"**Runs:** {self.runs}",
                "",
            ]
        )


def out_dir(argv):
    """The images' folder: the first argument, else docs/gallery."""
    return Path(argv[1]) if len(argv) > 1 else DOCS


def pct(x):
    """``x`` (a ratio) in percent, one decimal."""
    return f"{100 * x:.1f} %"


def environ_work():
    """A scratch folder for the runs: ``$GALLERY_WORK`` or a new temporary
    one."""
    import tempfile

    w = os.environ.get("GALLERY_WORK")
    return Path(w) if w else Path(tempfile.mkdtemp(prefix="monolayer-gallery-"))
