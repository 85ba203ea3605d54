"""Oleo-pneumatic gear (landing_jax/_oleo.py) against independent truth: the closed-form
compression energy of the air spring, the linear gear it reduces to, exact contact and the
single-landing solver under vmap. Gradients against finite differences (pre-charge, air volume,
orifice):
tests/test_optimize_oleo.py::test_loop_gradient_on_oleo_gear_matches_finite_differences."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import landing_jax as lj
from landing_jax._dynamics import Landing
from landing_jax._oleo import ATMOSPHERE_PSI

f64 = lambda v: jnp.asarray(v, dtype=float)
G = 32.174
SETTINGS = lj.SolverSettings(duration_s=0.3, max_steps=4096, rtol=1e-9, atol=1e-11)
TOUCHDOWN = lj.Touchdown.from_degrees(12.0, pitch_deg=3.0, roll_deg=1.0)


def drop_rig(exponent, weight_lb=6050.0, unsprung_lb=150.0, orifice_in=50.0, tyre=2.0e5, oil=0.0):
    """One oleo gear under the CG (heave only): p0 250 psia, V0 180 in^3, A 15 in^2; `oil`
    is the oil density (0: no orifice force)."""
    gear = lj.OleoGear(
        air_precharge_psi=f64([250.0]),
        air_volume_in3=f64([180.0]),
        piston_area_in2=f64([15.0]),
        orifice_diameter_in=f64([orifice_in]),
        rebound_orifice_diameter_in=f64([orifice_in]),
        discharge_coefficient=f64([0.8]),
        polytropic_exponent=f64([exponent]),
        oil_density_slug_ft3=f64([oil]),
        seal_friction_lb=f64([0.0]),
        stroke_ft=f64([0.8]),
        unsprung_weight_lb=f64([unsprung_lb]),
        tyre=lj.LinearTyre(f64([tyre])),
        stop_stiffness_lb_ft=f64([2.0e6]),
    )
    return lj.Aircraft(
        f64(weight_lb), f64(1.0), f64(1.0), f64(1.0), f64([0.0]), f64([0.0]), gear, ("main",)
    )


@pytest.mark.parametrize("exponent", [1.0, 1.4], ids=["isothermal", "adiabatic"])
def test_open_orifice_strut_conserves_the_closed_form_air_spring_energy(exponent):
    """No orifice damping (oil density 0), no friction, linear tyre: the strut is its air
    spring, so T + the analytic compression energy of the gas + tyre energy - gravity work is
    constant through the compression (written here from the textbook integral, not the
    library's): n = 1: p0 V0 ln(V0/V); n != 1: p0 V0/(n-1) [(V0/V)^(n-1) - 1]; minus p_atm A s."""
    ac = drop_rig(exponent)
    td = lj.Touchdown(sink_rate_ft_s=7.0)  # 4,600 ft lbf: the gas alone stops it before 0.8 ft
    settings = SETTINGS.replace(duration_s=0.16, n_output=321)
    traj = lj.simulate(ac, td, None, settings)
    s = np.asarray(traj.stroke_ft)[:, 0]
    assert 0.3 < s.max() < 0.75  # a real compression, short of bottoming
    p0, v0, a = 250.0 * 144, 180.0 / 1728, 15.0 / 144
    vol = v0 - a * s
    if exponent == 1.0:
        gas = p0 * v0 * np.log(v0 / vol)
    else:
        gas = p0 * v0 / (exponent - 1) * ((v0 / vol) ** (exponent - 1) - 1)
    gas = gas - ATMOSPHERE_PSI * 144 * a * s
    # heave and tyre from the state: u (unsprung, down) is y[6], its rate y[7]
    landing = Landing.build(ac, td, lj.Deck.still())
    m_u = 150.0 / G
    m_s = (6050.0 - 150.0) / G
    tyre = np.asarray(traj.tyre_deflection_ft)[:, 0]
    z_dot = np.asarray(traj.q_dot)[:, 0]
    z = np.asarray(traj.q)[:, 0]
    u = z - s - float(landing.stroke_datum_ft)
    u_dot = np.gradient(u, np.asarray(traj.time_s))  # only for the (small) unsprung KE
    kinetic = 0.5 * m_s * z_dot**2 + 0.5 * m_u * u_dot**2
    # lift = weight on the airframe: net -m_u g on the body (down positive), +m_u g on the wheel
    gravity = m_u * G * z - m_u * G * u
    energy = kinetic + gas + 0.5 * 2.0e5 * np.maximum(tyre, 0.0) ** 2 + gravity
    window = (s > 0.01) & (np.asarray(traj.time_s) < np.asarray(traj.time_s)[np.argmax(s)])
    assert window.sum() > 40
    e = energy[window]
    scale = 0.5 * (6050.0 / G) * 7.0**2
    # 2e-4 of the drop energy: the finite-difference unsprung KE and the integration
    assert np.ptp(e) / scale < 2e-4, np.ptp(e) / scale


def test_energy_method_matches_conservation_on_the_paper_aircraft():
    """docs/oleo.md: `Landing.energy_ft_lb` (the library's own closed forms) is conserved with no
    oil force, friction or tyre damping, on the three-gear aircraft and a still deck, in exact
    mode at rtol 1e-9: at every contact change and along the whole trajectory (its 101 output
    points, the state rebuilt from the histories). Measured 3.5e-10 at the contact changes and
    3.5e-10 along the trajectory, of the landing's energy; tolerance ~20x. The top-out stop does
    no work: the struts are rigid there until break-out."""
    ac = _undamped_paper_oleo()
    # undamped, the gear bounces: 23 events in 0.2 s, 20 contact changes and 3 break-outs (the
    # default cap of 8 ended the solve early, a truncation that went unreported until the cap's
    # check was live)
    settings = SETTINGS.replace(
        duration_s=0.2, n_output=101, contact="exact", max_contact_changes=24
    )
    traj = lj.simulate(ac, TOUCHDOWN, None, settings)
    landing = Landing.build(ac, TOUCHDOWN, lj.Deck.still())
    e0 = float(landing.energy_ft_lb(0.0, landing.initial_state(TOUCHDOWN)))
    # the events' states (the solver's own, just after each contact change)
    states = np.asarray(traj.contact_change_state)[np.isfinite(np.asarray(traj.contact_change_s))]
    times = np.asarray(traj.contact_change_s)[np.isfinite(np.asarray(traj.contact_change_s))]
    assert len(times) >= 3  # right main, left main, nose at least
    e = [float(landing.energy_ft_lb(t, jnp.asarray(y))) for t, y in zip(times, states)]
    events_drift = np.max(np.abs(np.asarray(e) - e0)) / e0
    # the trajectory: y = (q, q_dot, u, u_dot) with, on a still deck, the wheel's position u =
    # the tyre deflection and its rate u_dot = w_dot - s_dot (w_i = z - x_i theta + y_i phi)
    q, q_dot = np.asarray(traj.q), np.asarray(traj.q_dot)
    x, y = np.asarray(ac.gear_x_ft), np.asarray(ac.gear_y_ft)
    w_dot = q_dot[:, :1] - x * q_dot[:, 1:2] + y * q_dot[:, 2:3]
    u, u_dot = np.asarray(traj.tyre_deflection_ft), w_dot - np.asarray(traj.stroke_rate_ft_s)
    grid = np.concatenate([q, q_dot, u, u_dot], axis=1)
    energy = jax.vmap(landing.energy_ft_lb)(jnp.asarray(traj.time_s), jnp.asarray(grid))
    along = np.max(np.abs(np.asarray(energy) - e0)) / e0
    assert events_drift < 7e-9 and along < 7e-9, (events_drift, along)
    # the check has something to check: the energy moves between its forms (kinetic -> strut)
    assert float(np.max(np.asarray(traj.strut_force_lb))) > 1e4


def test_linearised_air_spring_on_a_stiff_tyre_reproduces_the_linear_gear():
    """air_spring = "linear", p0 = p_atm (no preload), no oil force, a 5 lb unsprung mass on a
    3e6 lbf/ft tyre damped at its critical value (no wheel hop): the airframe sees the paper's
    undamped landing with the series stiffness k k_t / (k + k_t), k = n p0 A^2 / V0 =
    300,000 lbf/ft. Compared: strut force on the airframe, airframe motion and strokes; the
    deck reaction differs by the unsprung impact (a ~30 us spike of c_t v at touchdown)."""
    k, k_t, n, area, w_u = 300_000.0, 3.0e6, 1.4, 20.0, 5.0
    c_t = 2 * np.sqrt(k_t * w_u / G)
    volume = n * ATMOSPHERE_PSI * 144 * (area / 144) ** 2 / k * 1728  # in^3
    three = lambda v: f64([v] * 3)
    gear = lj.OleoGear(
        air_precharge_psi=three(ATMOSPHERE_PSI),
        air_volume_in3=three(volume),
        piston_area_in2=three(area),
        orifice_diameter_in=three(50.0),
        rebound_orifice_diameter_in=three(50.0),
        discharge_coefficient=three(0.8),
        polytropic_exponent=three(n),
        oil_density_slug_ft3=three(0.0),
        seal_friction_lb=three(0.0),
        stroke_ft=three(2.0),
        unsprung_weight_lb=three(w_u),
        tyre=lj.LinearTyre(three(k_t), three(c_t)),
        stop_stiffness_lb_ft=three(2.0e6),
        air_spring="linear",
        stop_width_ft=1e-5,
    )
    paper = lj.kolar2003()
    oleo = eqx.tree_at(lambda a: a.gear, paper, gear)
    np.testing.assert_allclose(np.asarray(gear.air_stiffness_lb_ft()), k, rtol=1e-12)
    series = eqx.tree_at(lambda a: a.gear.stiffness_lb_ft, paper, three(k * k_t / (k + k_t)))
    td = lj.Touchdown.from_degrees(24.6, pitch_deg=3.0, roll_deg=1.0)
    settings = SETTINGS.replace(rtol=1e-7, atol=1e-9, max_steps=8192, duration_s=0.2, n_output=2001)
    a = lj.simulate(oleo, td, None, settings)
    b = lj.simulate(series, td, None, settings)
    peak_a = np.max(np.asarray(a.strut_force_lb), axis=0)
    peak_b = np.max(np.asarray(b.force_lb), axis=0)
    # O(m_u / m): 5 lb against the nose's ~1,590 lb share is 3e-3 (measured 1.9e-3, 1.2e-3,
    # 3.8e-3); the tyre's series compliance alone is 9%, so this tells the two apart
    np.testing.assert_allclose(peak_a, peak_b, rtol=5e-3)
    np.testing.assert_allclose(a.q, b.q, atol=5e-3 * float(np.max(np.abs(b.q))))
    # the airframe's motion differs by O(m_u / m) (measured 3.4e-3 of its amplitude), which moves
    # the nose's touchdown by 2.5e-5 s (the mains' by 9e-7 s); the struts are rigid until then
    np.testing.assert_allclose(a.loads.first_contact_s, b.loads.first_contact_s, atol=5e-5)
    np.testing.assert_allclose(
        a.loads.peak_stroke_ft, b.loads.peak_stroke_ft * k_t / (k + k_t), rtol=5e-3
    )


def test_smooth_contact_matches_exact_for_oleo_gear():
    ac = lj.kolar2003_oleo()
    smooth = lj.landing_loads(ac, TOUCHDOWN, None, SETTINGS.replace(rtol=1e-8, atol=1e-10))
    exact = lj.landing_loads(ac, TOUCHDOWN, None, SETTINGS.replace(contact="exact", rtol=1e-9))
    np.testing.assert_allclose(smooth.peak_force_lb, exact.peak_force_lb, rtol=1e-4)
    np.testing.assert_allclose(smooth.peak_stroke_ft, exact.peak_stroke_ft, rtol=1e-4)
    # the nose touches after the mains' wheels have hopped on their damped tyres; the smooth
    # switch (eps = 1e-3 ft) shifts that by ~2e-5 s (5e-4 of the time; the peaks by < 1e-4)
    np.testing.assert_allclose(smooth.first_contact_s, exact.first_contact_s, atol=5e-5)


def test_exact_contact_frees_a_strut_its_touchdown_breaks_out():
    """Case 3 of `experiments.speed`'s sinusoidal cases, on a still deck: 20.7 ft/s, pitch
    4.45 deg, roll -1.77 deg. The right main touches 18.4 ms after the left, and its damped
    tyre pushes at once, past the strut's pre-load. The phase that starts there used to keep
    that strut rigid at top-out (its locked set was judged under the old pushing set, and the
    phase's event only sees a pull fall through zero): 114,476 lbf on the right main by
    0.05 s, then missed_contact. The strut now starts the phase free, and exact contact
    agrees with smooth (the programs of the test above)."""
    ac = lj.kolar2003_oleo()
    td = lj.Touchdown.from_degrees(
        20.714393586006203,
        pitch_deg=float(np.degrees(0.07765121685792763)),
        roll_deg=float(np.degrees(-0.030890616333857944)),
    )
    smooth = lj.landing_loads(ac, td, None, SETTINGS.replace(rtol=1e-8, atol=1e-10))
    exact = lj.landing_loads(ac, td, None, SETTINGS.replace(contact="exact", rtol=1e-9))
    assert float(smooth.peak_force_lb[1]) < 7e4  # the right main's peak: ~66,000 lbf
    np.testing.assert_allclose(exact.peak_force_lb, smooth.peak_force_lb, rtol=1e-4)
    np.testing.assert_allclose(exact.peak_stroke_ft, smooth.peak_stroke_ft, rtol=1e-4)


def test_batch_of_oleo_landings_matches_single_solves():
    ac = lj.kolar2003_oleo()
    sink = f64([8.0, 12.0, 16.0])
    tds = jax.vmap(lambda v: lj.Touchdown.from_degrees(v, pitch_deg=3.0, roll_deg=1.0))(sink)
    settings = SETTINGS.replace(rtol=1e-8, atol=1e-10)
    batch = jax.vmap(lambda td: lj.landing_loads(ac, td, None, settings))(tds)
    for i, v in enumerate(np.asarray(sink)):
        one = lj.landing_loads(ac, lj.Touchdown.from_degrees(float(v), 3.0, 1.0), None, settings)
        np.testing.assert_allclose(batch.peak_force_lb[i], one.peak_force_lb, rtol=1e-6)
    assert np.all(np.diff(np.asarray(batch.peak_force_lb)[:, 1]) > 0)  # harder landing, more load


def test_top_out_equilibrium_and_free_flight():
    """In free flight the strut rests rigid at top-out (s = 0, `_top_out.py`): the stop's pull
    holds back the air pre-load (p0 - p_atm) A and carries the wheel the wing lifts, so the
    strut force on the airframe is -lift_ratio W_u, and nothing moves until the tyre touches
    (gap 0.2 ft: ~15 ms of free fall at 12 ft/s)."""
    ac = lj.kolar2003_oleo()
    gear = ac.gear
    td = lj.Touchdown.from_degrees(12.0, pitch_deg=3.0, roll_deg=1.0, gap_ft=0.2)
    landing = Landing.build(ac, td, lj.Deck.still())
    y0 = landing.initial_state(td)
    preload = (
        (np.asarray(gear.air_precharge_psi) - ATMOSPHERE_PSI)
        * 144
        * (np.asarray(gear.piston_area_in2) / 144)
    )
    lifted = np.asarray(gear.unsprung_weight_lb)  # lift_ratio = 1
    np.testing.assert_allclose(landing.top_out_pull_lb(0.0, y0), -preload - lifted, rtol=1e-12)
    traj = lj.simulate(ac, td, None, SETTINGS.replace(n_output=301))
    before = np.asarray(traj.time_s) < float(np.min(traj.loads.first_contact_s)) - 1e-3
    assert before.sum() > 5
    np.testing.assert_allclose(np.asarray(traj.stroke_ft)[before], 0.0, atol=1e-12)
    np.testing.assert_allclose(
        np.asarray(traj.strut_force_lb)[before], np.broadcast_to(-lifted, (before.sum(), 3))
    )
    np.testing.assert_allclose(np.asarray(traj.force_lb)[before], 0.0, atol=1e-9)
    # reported: full stroke (bottoming) and the return to top-out, per gear
    from landing_jax.io.outputs import history_columns, landing_metrics

    m = landing_metrics(traj, SETTINGS, [0.8] * 3, two_mass=True)
    peak = np.asarray(traj.loads.peak_stroke_ft)
    assert m["bottomed"] == {n: bool(p >= 0.8) for n, p in zip(ac.gear_names, peak)}
    assert set(m["topped_out"]) == set(ac.gear_names)
    cols = history_columns(traj, two_mass=True)
    np.testing.assert_array_equal(
        cols["nose_strut_force_lb"], np.asarray(traj.strut_force_lb)[:, 2]
    )


def test_a_drop_beyond_the_air_springs_capacity_bottoms():
    """docs/oleo.md: bottoming is reported. The drop rig (n = 1.4, no oil force) stores by full
    stroke (0.8 ft, V0/V = 5) p0 V0/(n-1) (5^0.4 - 1) - p_atm A s = 8,300 ft lbf in its gas and
    ~3,100 in its tyre (35,500 lbf on 2e5 lbf/ft): a 14 ft/s drop (1/2 m v^2 = 18,400 ft lbf)
    must reach the stop, a 7 ft/s one (4,600) must not. Same compiled solve as the energy test."""
    from landing_jax.io.cli_batch import sweep_metrics
    from landing_jax.io.outputs import landing_metrics

    settings = SETTINGS.replace(duration_s=0.16, n_output=321)
    drops = []
    for sink, bottoms in ((14.0, True), (7.0, False)):
        traj = lj.simulate(drop_rig(1.4), lj.Touchdown(sink_rate_ft_s=sink), None, settings)
        m = landing_metrics(traj, settings, [0.8], two_mass=True)
        assert m["bottomed"] == {"main": bottoms}, sink
        assert (float(np.max(np.asarray(traj.stroke_ft))) > 0.8) == bottoms, sink
        # the stroke used up is the strut's (0.8 ft); the rest went into the bottoming stop
        peak = float(traj.loads.peak_stroke_ft[0])
        assert m["max_stroke_ft"]["main"] == min(peak, 0.8), sink
        assert m["bottoming_stop_overrun_ft"]["main"] == max(peak - 0.8, 0.0), sink
        assert (m["bottoming_stop_overrun_ft"]["main"] > 0) == bottoms, sink
        drops.append(traj.loads)
    # a sweep's summary counts the case on the stop: cases_at_full_stroke (the two drops as a
    # two-case batch, the 14 ft/s one first)
    batch = jax.tree.map(lambda *x: jnp.stack(x), *drops)
    cols = {"case": np.arange(2), "sink_rate_ft_s": np.array([14.0, 7.0])}
    summary = sweep_metrics(cols, batch, ("main",), [0.8])
    assert summary["cases_at_full_stroke"] == {"main": 1}
    assert summary["peak_stroke_ft"]["main"]["max"] > 0.8


def test_undamped_struts_top_out_and_the_cap_on_contact_changes_is_loud():
    """With no oil force, friction or tyre damping the struts give back all they stored: the
    mains, having compressed, extend to top-out (s <= 0) within 0.3 s, and `topped_out` says so;
    the nose, touching last, is still on its way back (the damped paper gear tops out nowhere,
    test_top_out_equilibrium_and_free_flight). The same gear has 23 events in 0.2 s in exact
    mode (20 contact changes, 3 break-outs), beyond the default cap of 8: a single-case call
    raises, naming `max_contact_changes` (docs/accuracy.md, "Failures are loud")."""
    from landing_jax.io.outputs import landing_metrics

    ac = _undamped_paper_oleo()
    td = lj.Touchdown.from_degrees(12.0, pitch_deg=3.0, roll_deg=1.0, gap_ft=0.2)
    traj = lj.simulate(ac, td, None, SETTINGS.replace(n_output=301))  # the top-out test's solve
    m = landing_metrics(traj, SETTINGS, [0.8] * 3, two_mass=True)
    assert m["topped_out"] == {"left_main": True, "right_main": True, "nose": False}
    assert np.all(np.asarray(traj.stroke_ft)[-1, 2] > 0.1)
    exact = SETTINGS.replace(contact="exact", rtol=1e-9)  # the smooth-vs-exact test's solve
    with pytest.raises(
        eqx.EquinoxRuntimeError, match="more contact changes than solver.max_contact_changes"
    ):
        lj.landing_loads(ac, TOUCHDOWN, None, exact)
    status = lj.landing_loads(ac, TOUCHDOWN, None, exact, throw=False).status
    assert lj.Status(int(status)) == lj.Status.too_many_contact_changes


def _undamped_paper_oleo():
    """The paper's oleo aircraft with no oil force at all (rho = 0), no friction and no tyre
    damping: a conservative gear."""
    ac = lj.kolar2003_oleo()
    big = f64([50.0, 50.0, 50.0])
    zero = f64([0.0] * 3)
    return eqx.tree_at(
        lambda a: (
            a.gear.orifice_diameter_in,
            a.gear.rebound_orifice_diameter_in,
            a.gear.seal_friction_lb,
            a.gear.oil_density_slug_ft3,
            a.gear.tyre.damping_lb_s_ft,
        ),
        ac,
        (big, big, zero, zero, zero),
    )


def test_tyre_tables_and_metering_pin():
    """A linear table tyre is the linear tyre (force and energy); a metering pin narrows the
    orifice by pi/4 d_pin^2 at its stroke (linear interpolation)."""
    k = f64([2.0e5, 1.0e5])
    lin = lj.LinearTyre(k)
    x = jnp.stack([jnp.linspace(0.0, 0.5, 5)] * 2)
    table = lj.TableTyre(x, x * k[:, None])
    d = f64([0.13, -0.02])
    np.testing.assert_allclose(table.force_lb(d, d), lin.force_lb(d, d), rtol=1e-12)
    np.testing.assert_allclose(
        table.potential_ft_lb(f64([0.13, 0.31])), lin.potential_ft_lb(f64([0.13, 0.31])), rtol=1e-12
    )
    # a stiffening tyre: energy is the trapezoid of the table (exact for piecewise linear)
    curve = lj.TableTyre(f64([[0.0, 0.1, 0.2]]), f64([[0.0, 1e4, 3e4]]))
    np.testing.assert_allclose(curve.potential_ft_lb(f64([0.2])), 0.5 * 0.1 * 1e4 + 0.5 * 0.1 * 4e4)
    ac = lj.kolar2003_oleo()
    pin = eqx.tree_at(
        lambda g: (g.pin_stroke_ft, g.pin_diameter_in),
        ac.gear,
        (f64([[0.0, 0.8]] * 3), f64([[0.2, 0.6]] * 3)),
        is_leaf=lambda v: v is None,
    )
    area = np.asarray(pin.compression_orifice_area_ft2(f64([0.4] * 3)))
    d_o = np.asarray(ac.gear.orifice_diameter_in)
    np.testing.assert_allclose(area, np.pi / 4 * (d_o**2 - 0.4**2) / 144, rtol=1e-12)


def test_non_finite_oleo_parameter_fails_loudly():
    ac = lj.kolar2003_oleo()
    bad = eqx.tree_at(lambda a: a.gear.air_precharge_psi, ac, f64([jnp.nan, 250.0, 150.0]))
    with pytest.raises(eqx.EquinoxRuntimeError, match=r"non-finite \(NaN or inf\) aircraft"):
        jax.block_until_ready(lj.landing_loads(bad, TOUCHDOWN, None, SETTINGS))


def test_rigid_kinematics_take_the_oleo_gear():
    """Heights zero, struts vertical: rigid and linear kinematics differ only by the small-angle
    terms, which shrink faster than the touchdown (measured 1.2-3.6e-3 at 12 ft/s, 3 deg, 1 deg;
    2.6e-5-1.0e-4 at a quarter of that, checked here)."""
    ac = lj.kolar2003_oleo()
    settings = SETTINGS.replace(rtol=1e-8, atol=1e-10)
    td = lj.Touchdown.from_degrees(3.0, pitch_deg=0.75, roll_deg=0.25)
    lin = lj.landing_loads(ac, td, None, settings)
    rig = lj.landing_loads(ac, td, None, settings.replace(kinematics="rigid"))
    np.testing.assert_allclose(rig.peak_force_lb, lin.peak_force_lb, rtol=2e-4)


def test_oleo_sensitivities_match_finite_differences():
    """batch_sensitivities on the oleo gear (forward mode, vmap(jacfwd)) against
    central differences of the peak loads in the right main's pre-charge."""
    from landing_jax._batch import CaseBatch
    from landing_jax._sensitivity import batch_sensitivities, parameter_names

    ac = lj.kolar2003_oleo()
    td = jax.tree.map(lambda x: x[None], lj.Touchdown.from_degrees(9.0, pitch_deg=3.0))
    deck = jax.tree.map(lambda x: jnp.asarray(x)[None], lj.Deck.still())
    settings = lj.SolverSettings(duration_s=0.3, max_steps=2048, rtol=1e-8, atol=1e-10)
    sens = batch_sensitivities(ac, CaseBatch(td, deck), settings)
    j = parameter_names(ac).index("air_precharge_psi.right_main")
    h = 0.5
    peak = lambda p: np.asarray(
        lj.landing_loads(
            eqx.tree_at(
                lambda a: a.gear.air_precharge_psi, ac, ac.gear.air_precharge_psi.at[1].set(p)
            ),
            lj.Touchdown.from_degrees(9.0, pitch_deg=3.0),
            None,
            settings,
        ).peak_force_lb
    )
    fd = (peak(250.0 + h) - peak(250.0 - h)) / (2 * h)
    np.testing.assert_allclose(np.asarray(sens.d_force_d_param)[0, :, j], fd, rtol=2e-3, atol=1e-3)
    assert abs(fd[1]) > 1.0  # the right main's load depends on its own pre-charge


# The sized design at step 24 of an L-BFGS sizing from the kolar2003_oleo preset (docs/sizing.md,
# "Oleo sizing with a metering pin"): main pre-charge on its 400 psia bound, air volumes and the
# nose orifice on their lower bounds (0.15 in on a 6 in^2 piston: an oil damping rate of ~1e4
# 1/s on the 60 lb nose wheel), a 4-station pin on every strut
STIFF_DESIGN = dict(
    air_precharge_psi=[399.999168224248, 399.999168224248, 165.46926969600145],
    air_volume_in3=[160.00027635559036, 160.00027635559036, 65.00013261448913],
    orifice_diameter_in=[0.7498770151701242, 0.7498770151701242, 0.15000028456826767],
    pin_diameter_in=[[0.34242487694706686, 0.06943202422931807, 0.1579712332289038,
                      0.2114657854939706]] * 2
    + [[0.040489014490341216, 0.03661907589836989, 0.033161010212998644, 0.03345265841524795]],
)  # fmt: skip


def test_gradient_through_a_stiff_oil_damper():
    """Reverse mode through the smooth solve where the oil damper is stiff: the nose stroke's
    derivative in the main pre-charge on SS5 case 8 of that sizing's 32 training cases. The
    error control alone accepted steps with h |lambda| > 3.5 on the nose wheel's damped mode
    (outside Tsit5's stability interval; the mode's amplitude was below the tolerance), and the
    gradient came out -51.18 per unit ln p0 against -0.0038177. The solver now caps every step
    at h |lambda| <= 2.5 (`_smooth_solve._stability_cap`). Reference: the same derivative at
    rtol 1e-9, where reverse mode gives -0.00381766 with and without the cap and central
    differences (h = 1e-4) agree (`_REF`)."""
    from landing_jax.io.cases_config import case_study_from_config

    raw = {
        "kind": "batch",
        "seed": 5,
        "aircraft": {"preset": "kolar2003_oleo"},
        "deck": {"model": "spectral", "sea_state": 5},
        "cases": {"count": 32, "sea_state": 5, "generator": "latin_hypercube"},
        "solver": {"duration_s": 0.6, "max_steps": 2048, "rtol": 1e-6, "atol": 1e-8},
    }
    study = case_study_from_config(raw, "stiff.toml")
    cases = jax.tree.map(lambda a: a[8:9], study.cases)
    ac = study.simulation.aircraft
    ac = eqx.tree_at(
        lambda a: (
            a.gear.air_precharge_psi,
            a.gear.air_volume_in3,
            a.gear.orifice_diameter_in,
            a.gear.pin_stroke_ft,
            a.gear.pin_diameter_in,
        ),
        ac,
        (
            f64(STIFF_DESIGN["air_precharge_psi"]),
            f64(STIFF_DESIGN["air_volume_in3"]),
            f64(STIFF_DESIGN["orifice_diameter_in"]),
            jnp.tile(f64([0.0, 0.8 / 3, 1.6 / 3, 0.8]), (3, 1)),
            f64(STIFF_DESIGN["pin_diameter_in"]),
        ),
        is_leaf=lambda x: x is None,
    )

    def nose_stroke(scale):
        p0 = ac.gear.air_precharge_psi * jnp.stack([scale, scale, 1.0])
        loads = lj.batch_loads(eqx.tree_at(lambda a: a.gear.air_precharge_psi, ac, p0), cases,
                               study.simulation.settings)  # fmt: skip
        return loads.peak_stroke_ft[0, 2]

    value, grad = jax.jit(jax.value_and_grad(nose_stroke))(1.0)
    assert float(value) == pytest.approx(0.186310, abs=1e-6)
    assert float(grad) == pytest.approx(_REF, rel=2e-3)


_REF = -0.00381766
