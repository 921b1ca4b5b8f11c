import math

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, campbell, cycloidal_torque, simulate, stability_map
from armocp.plotting import plot_growth_rates, plot_sweep, plot_tip, plot_trajectory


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
    assert labels[0] == "branch 1: 5.362 rad/s at Ω = 0"        # the clamped arm's beta p_1^2, not "mode 1" of the model
    assert ax.get_lines()[-2].get_linestyle() != ax.get_lines()[-1].get_linestyle()   # told apart by style too


def test_growth_rate_and_sweep_plots(tmp_path):
    fig = plot_growth_rates([5.0, 7.5, 10.0], [-1e-9, 6.7, math.nan], tmp_path / "g.png", title="f")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["growth rate", "no periodic orbit found"]
    assert ax.get_title() == "f (dotted: no periodic orbit found)" and ax.get_ylabel() == "growth rate ln|μ|/T [1/s]"
    fig = plot_sweep([0.0, 45.0], {"manoeuvre.residual_tip_amplitude_m": [1e-3, 2e-3], "a.b_rad_s": [1.0, 2.0]},
                     tmp_path / "s.png", parameter="parameters.setting_angle_deg", title="sw")
    assert [a.get_ylabel() for a in fig.axes] == ["residual_tip_amplitude_m", "b_rad_s"]
    assert fig.axes[-1].get_xlabel() == "parameters.setting_angle_deg"
    for name in "gs":
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="at least one column"):
        plot_sweep([1.0], {})


def test_a_figure_written_to_a_file_is_drawn_outside_pyplot(tmp_path):
    """A written figure has a canvas of its own (a thread may draw it, nothing is left open in pyplot); one without
    a path is pyplot's, to be shown."""
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    before = plt.get_fignums()
    fig = plot_growth_rates([5.0, 7.5], [1.0, 2.0], tmp_path / "g.png")
    assert isinstance(fig.canvas, FigureCanvasAgg) and plt.get_fignums() == before
    shown = plot_growth_rates([5.0, 7.5], [1.0, 2.0])
    assert shown.number in plt.get_fignums()
    plt.close(shown)


def _range_check(points, residual, richer, design_points, parameters):
    from armocp.ocp import RangeCheck
    return RangeCheck.from_residuals(parameters, points, residual, richer, 1e-6, design_points)


def test_a_range_check_is_drawn_against_its_parameter_with_the_bar_and_the_design_points(tmp_path):
    from armocp.plotting import plot_range_check

    x = np.linspace(0.8, 1.2, 41)
    r = 1e-6 * np.abs(np.sin(20 * (x - 1.0))) + 1e-9
    richer = np.where(x < 0.9, np.nan, 1.3 * r)                     # not checked below 0.9
    check = _range_check(x[:, None], r, richer, [[0.8], [1.0], [1.2]], ("rigidity",))
    fig = plot_range_check(check, tmp_path / "r.png")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "EI factor" and ax.get_yscale() == "log"
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert np.allclose(lines["design model"].get_ydata(), r)        # every grid point, in order
    assert np.allclose(lines["richer model"].get_xdata(), x[x >= 0.9])    # the points checked only
    assert list(lines["design points"].get_xdata()) == [0.8, 1.0, 1.2]
    assert lines[f"worst {check.worst:.3g} m"].get_xdata()[0] == check.worst_point["rigidity"] == x[np.nanargmax(richer)]
    assert list(lines["bar 1e-06 m"].get_ydata()) == [1e-6, 1e-6]
    assert fig.texts[0].get_text().startswith("NOT met")
    assert (tmp_path / "r.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_two_ranges_are_a_heat_map_per_model_and_three_the_worst_over_the_others(tmp_path):
    from armocp.plotting import plot_range_check

    a, b = np.meshgrid(np.linspace(0.8, 1.2, 5), np.linspace(0.0, 24.08, 4), indexing="ij")   # the first slowest
    pts = np.column_stack([a.ravel(), b.ravel()])
    r = 1e-6 * (0.1 + np.abs(pts[:, 0] - 1.0) * (1.0 + pts[:, 1]))
    fig = plot_range_check(_range_check(pts, r, 2 * r, [[1.0, 0.0]], ("rigidity", "tip_mass")), tmp_path / "h.png")
    maps = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in maps] == ["design model", "richer model"]
    assert maps[0].get_xlabel() == "EI factor" and maps[0].get_ylabel() == "tip mass [kg]"
    z = maps[0].collections[0].get_array().reshape(4, 5)             # rows: tip mass, columns: EI factor
    assert np.allclose(10 ** z, r.reshape(5, 4).T)
    fig = plot_range_check(_range_check(pts, r, np.full(len(r), np.nan), [[1.0, 0.0]], ("rigidity", "tip_mass")))
    assert [ax.get_title() for ax in fig.axes if ax.get_title()] == ["design model"]       # no richer model checked
    import matplotlib.pyplot as plt
    plt.close(fig)
    p3 = np.array([[x, y, z] for x in (0.8, 1.0, 1.2) for y in (0.0, 1.0) for z in (0.0, 0.01)])
    r3 = 1e-7 * (1 + np.arange(len(p3)))
    fig = plot_range_check(_range_check(p3, r3, r3, [[1.0, 0.0, 0.0]], ("rigidity", "tip_mass", "damping")),
                           tmp_path / "p.png")
    assert [ax.get_xlabel() for ax in fig.axes] == ["EI factor", "tip mass [kg]", "damping ratio ζ"]
    worst_over_others = fig.axes[0].get_lines()[0].get_ydata()
    assert np.allclose(worst_over_others, r3.reshape(3, 4).max(axis=1))
