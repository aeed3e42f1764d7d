"""Regenerate the README's report figures (docs/report/*.png) from a run's bag.

Run from the project root: ``PYTHONPATH=. .venv/bin/python tools/make_report_figures.py BAG``
with the bag of a ``make demo`` run. The figures are the report's own (`report.render.figures`),
scaled to three quarters and reduced to a 256-colour palette to keep them small.
"""

import io
import sys
from pathlib import Path

from PIL import Image

from steertune_ros.report.data import load_report_data
from steertune_ros.report.render import figures

OUT = Path(__file__).resolve().parents[1] / "docs" / "report"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: make_report_figures.py BAG", file=sys.stderr)
        return 64
    OUT.mkdir(parents=True, exist_ok=True)
    for name, png in figures(load_report_data(argv[0])).items():
        img = Image.open(io.BytesIO(png)).convert("RGB")
        img = img.resize((img.width * 3 // 4, img.height * 3 // 4), Image.LANCZOS)
        img.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(OUT / f"{name}.png",
                                                                         optimize=True)
        print(OUT / f"{name}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
