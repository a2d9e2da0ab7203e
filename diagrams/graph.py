"""Diagram graphs: Graphviz text always, SVG when the ``dot`` renderer is installed."""

import shutil
import subprocess
from pathlib import Path

from pydrake.systems.framework import Diagram


def graphviz_text(diagram: Diagram) -> str:
    """The diagram as Graphviz, the plant's ports split into inputs and outputs."""
    return diagram.GetGraphvizString(max_depth=2, options={"plant/split": "I/O"})


def write_graph(diagram: Diagram, stem: Path) -> list[str]:
    """Writes ``stem.dot`` and, if ``dot`` is installed, ``stem.svg``. Returns messages."""
    stem = Path(stem)
    dot_path = stem.with_suffix(".dot")
    dot_path.write_text(graphviz_text(diagram))
    dot = shutil.which("dot")
    if dot is None:
        return [
            f"wrote {dot_path}; Graphviz 'dot' is not installed, so no SVG: install it "
            f"(apt-get install graphviz) and run: dot -Tsvg {dot_path} -o {stem}.svg"
        ]
    subprocess.run([dot, "-Tsvg", str(dot_path), "-o", str(stem.with_suffix(".svg"))], check=True)
    return []
