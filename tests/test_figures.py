"""The maps' log axes: labels in plain text (no mathtext to parse), at the ticks matplotlib chooses."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from pictune.study.figures import few_minor_ticks, plain_power  # noqa: E402


@pytest.mark.parametrize(
    "value, label",
    [(1e-3, "10\u207b\u00b3"), (2e-3, "2\u00d710\u207b\u00b3"), (1.0, "1"), (10.0, "10"), (20.0, "20"), (1.5, "1.5"),
     (5e-5, "5\u00d710\u207b\u2075"), (1e12, "10\u00b9\u00b2")],
)  # fmt: skip
def test_a_log_label_is_a_plain_power_of_ten(value, label):
    assert plain_power(value) == label


def test_log_axes_label_their_decades_in_plain_text():
    fig, ax = plt.subplots()
    ax.scatter([1e-4, 1e-1], [3e-5, 2e-2])
    ax.set_xscale("log")
    ax.set_yscale("log")
    few_minor_ticks(ax)
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.yaxis.get_ticklabels() + ax.xaxis.get_ticklabels() if t.get_text()]
    plt.close(fig)
    assert labels and not any("$" in t for t in labels)  # no mathtext
    assert "10\u207b\u00b2" in labels and "10\u207b\u00b3" in labels
