"""Figures laid out and saved from several threads at once (as ``reproduce`` draws the studies'
figures): every figure complete, no parser error."""
import threading

from matplotlib.figure import Figure

from admit_course import atomic
from admit_course.drawing import LOCK, tight_layout


def _figure(k: int, i: int) -> Figure:
    fig = Figure(figsize=(4, 3))
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, k])
    ax.set_xlabel(r"$\hat{\tau}_{%d}$ / N m" % i)
    ax.set_ylabel(r"$\rho_\infty \sqrt{e_{%d}^2}$" % k)
    ax.set_title(r"$\frac{a_%d}{b}$" % i)
    return fig


def test_threads_lay_out_and_save_figures_with_mathtext(tmp_path):
    errors, n = [], 12

    def draw(k):
        try:
            for i in range(n):
                fig = _figure(k, i)
                tight_layout(fig)
                atomic.save_figure(fig, tmp_path / f"f{k}_{i}.png")
        except Exception as exc:          # noqa: BLE001 -- collected, asserted below
            errors.append(repr(exc))

    threads = [threading.Thread(target=draw, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    files = sorted(tmp_path.glob("*.png"))
    assert len(files) == 3 * n
    assert all(f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for f in files)


def test_the_lock_is_reentrant():
    """A save inside a held lock (a layout that saves, a film frame drawn while saving) does not
    deadlock."""
    with LOCK, LOCK:
        tight_layout(_figure(1, 1))
