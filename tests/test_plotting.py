import math

import numpy as np

from armocp import ArmModel, ArmParameters, campbell, cycloidal_torque, simulate, stability_map
from armocp.plotting import plot_tip, plot_trajectory


def test_plots_write_png(tmp_path):
    m = ArmModel(ArmParameters.paper(), (1,))
    tr = simulate(m, cycloidal_torque(m, math.radians(22.5), 2.0), 3.0)
    plot_trajectory([tr, tr], tmp_path / "a.png", labels=["one", "two"], title="t")
    plot_tip([tr], ["tip"], tmp_path / "b.png")
    campbell(m, np.linspace(0, 5, 11)).plot(tmp_path / "c.png")
    rigid = lambda psi: ArmModel(ArmParameters.paper(setting_angle=psi, S1=math.inf, S2=math.inf), (1,))  # noqa: E731
    stability_map(rigid, np.linspace(0, 5, 6), "Psi", [0.0, 1.0]).plot(tmp_path / "d.png")
    for name in "abcd":
        data = (tmp_path / f"{name}.png").read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_campbell_plot_has_a_legend_for_the_speed_lines():
    m = ArmModel(ArmParameters.paper(), (1,))
    ax = campbell(m, np.linspace(0, 5, 6)).plot()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[-2:] == ["ω = Ω (once per revolution)", "ω = 2Ω (twice per revolution)"]
    assert labels[0] == "mode 1"
    assert ax.get_lines()[-2].get_linestyle() != ax.get_lines()[-1].get_linestyle()   # told apart by style too
