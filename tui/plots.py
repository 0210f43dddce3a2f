"""The plot view: the time series a BotLab report needs (wheel speeds against setpoints, pose
error, particle-filter update time), drawn with plotext."""

from __future__ import annotations

from textual.containers import Vertical
from textual_plotext import PlotextPlot

from tui.runtime import Snapshot

PLOTS = (
    ("wheel speeds [m/s]", ("left wheel [m/s]", "left setpoint [m/s]", "right wheel [m/s]",
                            "right setpoint [m/s]")),
    ("SLAM position error [m]", ("pose error [m]",)),
    ("particle filter update [ms]", ("filter update [ms]",)),
)


class PlotView(Vertical):
    """Three stacked plots of the latest samples."""

    DEFAULT_CSS = """
    PlotView {
        height: 1fr;
    }
    PlotView PlotextPlot {
        height: 1fr;
    }
    """

    def compose(self):
        for _title, _series in PLOTS:
            yield PlotextPlot()

    def show(self, snapshot: Snapshot) -> None:
        for widget, (title, names) in zip(self.query(PlotextPlot), PLOTS):
            plt = widget.plt
            plt.clear_data()
            plt.title(title)
            for name in names:
                data = snapshot.series.get(name)
                if data is not None and len(data[0]) > 1:
                    times = (data[0] - data[0][-1]) / 1e6
                    plt.plot(times.tolist(), data[1].tolist(), label=name.split(" [")[0],
                             marker="braille")
            plt.xlabel("t − now [s]")
            widget.refresh()
