"""PNG plots of evaluation results (matplotlib, headless, byte-stable)."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def plot_curve(series: list[tuple[str, list[dict], dict]]) -> bytes:
    """Accuracy on labeled rooms against coverage, one point per k-of-L rule, with direct for
    reference: one curve per (name, curve rows, direct row) of `series`."""
    fig, ax = plt.subplots(figsize=(5, 4))
    for i, (name, curve, direct) in enumerate(series):
        colour = f"C{i}"
        ax.plot([r["coverage"] for r in curve], [r["accuracy"] for r in curve], "o-", color=colour,
                label=f"polling, k of L ({name})")
        for r in curve:
            ax.annotate(f"k={r['k']}", (r["coverage"], r["accuracy"]), textcoords="offset points", xytext=(4, -10),
                        fontsize=7, color=colour)
        ax.plot([direct["coverage"]], [direct["accuracy"]], "s", color=colour, mfc="white", label=f"direct ({name})")
    ax.set_xlabel("coverage (share of rooms labeled)")
    ax.set_ylabel("accuracy on labeled rooms")
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=7)
    return _png(fig)


def _bars(rows: list[dict], title: str, height: float) -> bytes:
    names = [r["name"] for r in rows]
    direct = [r["direct_accuracy"] for r in rows]
    polling = [r["polling_accuracy"] if r["polling_accuracy"] is not None else 0.0 for r in rows]
    y = range(len(rows))
    fig, ax = plt.subplots(figsize=(6.5, height))
    ax.barh([i - 0.2 for i in y], direct, height=0.4, label="direct accuracy")
    ax.barh([i + 0.2 for i in y], polling, height=0.4, label="polling accuracy (labeled rooms)")
    ax.set_yticks(list(y), [f"{n} ({r['rooms']})" for n, r in zip(names, rows)], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 1.0)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    return _png(fig)


def plot_per_type(rows: list[dict], prompt: str = "") -> bytes:
    title = "accuracy per room type (rooms)" + (f", prompt: {prompt}" if prompt else "")
    return _bars(rows, title, max(2.5, 0.28 * len(rows) + 1))


def plot_per_object(rows: list[dict]) -> bytes:
    return _bars(rows, "accuracy of rooms holding each object category (rooms)", max(2.5, 0.2 * len(rows) + 1))
