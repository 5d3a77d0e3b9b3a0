"""Run every problem and collect one figure per problem into docs/gallery/ for the README.

    python scripts/make_gallery.py [--only NAME ...] [--out results/gallery]

Each problem runs in its full setting (as ``occtrl run NAME``) into ``--out/NAME``; the
figure named in GALLERY (or the first PNG it writes) is copied to ``docs/gallery/NAME.png``
and the README section between the gallery markers is rewritten.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from occtrl import catalog  # noqa: E402

#: the figure that represents each problem (default: the first PNG it writes)
GALLERY = {
    "hsmm_lqt_talos": "hsmm_lqt.png",
    "mpc_bimanual_talos": "mpc_bimanual.png",
    "hsmm_wbc_talos": "hsmm_wbc.png",
    "ioc_experiment": "ioc.png",
    "ilc_arm": "ilc.png",
    "viapoint_rl": "learning_curves_1d.png",
    "lasa_demos": "demos.png",
    "lasa_ds_benchmark": "flow_Snake.png",
    "fig4_ds": "fig4_ds.png",
}
START, END = "<!-- gallery:start -->", "<!-- gallery:end -->"


def _copy_scaled(src: Path, dst: Path, width: int = 1400) -> None:
    """Copy a figure, scaled down to ``width`` pixels when wider (keeps the repo small)."""
    from PIL import Image  # matplotlib depends on pillow

    im = Image.open(src)
    if im.width <= width:
        shutil.copy(src, dst)
        return
    im.convert("RGB").resize((width, int(im.height * width / im.width)), Image.LANCZOS).save(dst, optimize=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="problem names (default: all)")
    ap.add_argument("--out", default=str(ROOT / "results" / "gallery"))
    ap.add_argument("--readme-only", action="store_true", help="only rewrite the README section")
    args = ap.parse_args()
    gallery = ROOT / "docs" / "gallery"
    gallery.mkdir(parents=True, exist_ok=True)
    probs = catalog.discover()
    for name, prob in probs.items():
        if args.readme_only or (args.only and name not in args.only):
            continue
        out = Path(args.out) / name
        t0 = time.perf_counter()
        print(f"[gallery] {name} ...", flush=True)
        prob.run(out)
        pngs = sorted(out.glob("*.png"))
        pick = out / GALLERY[name] if name in GALLERY else (pngs[0] if pngs else None)
        if pick is not None and pick.exists():
            _copy_scaled(pick, gallery / f"{name}.png")
        print(f"[gallery] {name} done in {time.perf_counter() - t0:.1f} s", flush=True)
    rows = []
    for name, prob in sorted(probs.items(), key=lambda kv: (not kv[1].default, kv[0])):  # the main job first
        img = gallery / f"{name}.png"
        if img.exists():
            rows.append(f"### `{name}`\n\n{prob.description}  \n`occtrl run {name}`\n\n![{name}](docs/gallery/{name}.png)\n")
    readme = ROOT / "README.md"
    text = readme.read_text()
    if START in text and END in text:
        head, rest = text.split(START, 1)
        _, tail = rest.split(END, 1)
        readme.write_text(head + START + "\n\n" + "\n".join(rows) + "\n" + END + tail)
        print(f"[gallery] README gallery: {len(rows)} problems")


if __name__ == "__main__":
    main()
