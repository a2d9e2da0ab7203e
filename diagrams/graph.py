"""Diagram graphs: Graphviz text always, SVG when the ``dot`` renderer is installed."""

import shutil
import subprocess
from pathlib import Path

from pydrake.systems.framework import Diagram


def graphviz_text(diagram: Diagram) -> str:
    """The diagram as Graphviz, the plant's ports split into inputs and outputs."""
    return diagram.GetGraphvizString(max_depth=2, options={"plant/split": "I/O"})


# The formats ``dot`` renders for ``graph --out FILE.EXT`` (FILE.dot, the source, is always
# written beside it).
RENDERED_FORMATS = ("svg", "png", "pdf")


def write_graph(
    diagram: Diagram, stem: Path, fmt: str = "svg", required: bool = False
) -> list[str]:
    """Writes ``stem.dot`` and, if ``dot`` is installed, ``stem.<fmt>`` (one of
    RENDERED_FORMATS); ``required``: the caller checked that ``dot`` is there (the render
    is what was asked for). Returns messages."""
    stem = Path(stem)
    dot_path = stem.with_suffix(".dot")
    dot_path.write_text(graphviz_text(diagram))
    dot = shutil.which("dot")
    if dot is None:
        if required:
            raise RuntimeError(f"Graphviz 'dot' is not installed: cannot render {stem}.{fmt}")
        return [
            f"wrote {dot_path}; Graphviz 'dot' is not installed, so no SVG: install it "
            f"(apt-get install graphviz) and run: dot -Tsvg {dot_path} -o {stem}.svg"
        ]
    target = stem.with_suffix(f".{fmt}")
    subprocess.run([dot, f"-T{fmt}", str(dot_path), "-o", str(target)], check=True)
    return []
