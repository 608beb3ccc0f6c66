"""The ANFIS rule surface u(E, EC), drawn like Fig. 4 of seed 000."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .anfis import Anfis


def plot_rule_surface(fis: Anfis, path: Path, title: str = "", n: int = 41) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo = fis.centers.min(axis=1)
    hi = fis.centers.max(axis=1)
    E, EC = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
    U = fis(E.ravel(), EC.ravel()).reshape(E.shape)
    fig = plt.figure(figsize=(5.0, 4.0), dpi=80)
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(E, EC, U, cmap="viridis", linewidth=0, antialiased=False)
    ax.set_xlabel("E")
    ax.set_ylabel("EC")
    # matplotlib turns a 3-D axis label with the view: at this azimuth it came out upside
    # down ("(N) n"); held at 90 degrees it reads bottom to top, as on any y axis
    ax.zaxis.set_rotate_label(False)
    ax.set_zlabel("u (N)", rotation=90)
    ax.set_title(title or "ANFIS control surface", fontsize=10)
    ax.view_init(elev=25, azim=-130)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # No software/date metadata: the same design gives the same bytes.
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
    return path
