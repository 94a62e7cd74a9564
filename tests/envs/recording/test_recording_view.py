"""What a reviewer sees when a recording opens in the Rerun viewer: each kind's application id and default
blueprint, read back from the file as the viewer gets it (tabs, views, time ranges, state lanes,
panels, the events' columns); the scenario and result documents; the optional increments; the
compaction on close where asked for; and a gym episode recorded through RunRecorder's episode methods (actions,
rewards and observations as scalars, ``review``'s summary)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from ins_testbed import version
from ins_testbed.align.stillness import DETECTORS
from ins_testbed.cli import main
from ins_testbed.envs.align_timing.env import SUMMARY_FEATURES
from ins_testbed.envs.recording import RunRecorder, default_blueprint
from ins_testbed.envs.recording.compaction import compact_rrd
from ins_testbed.envs.recording.entities import APPLICATION_IDS, KINDS
from ins_testbed.envs.testbed.sim import ParkedVehicle
from ins_testbed.report.reader import load_recording
from ins_testbed.report.summary import summarize

from .recording_support import read_blueprint

#: The tabs each kind opens with, and the first one shown.
TABS = {
    "align": ["alignment errors: coarse", "estimates vs truth: coarse", "IMU", "run"],
    "montecarlo": ["alignment errors: coarse", "estimates vs truth: coarse", "IMU", "run"],
    "detect": ["stillness detectors", "IMU", "run"],
    "align-timing": ["agent", "observation", "IMU", "run"],
    "compare": ["methods", *(f"errors: {m}" for m in ("coarse", "i0", "i0-nolat", "kf", "smooth")), "IMU", "run"],
    "align-log": ["errors vs the log: coarse", "estimates vs the log: coarse", "stillness detectors"] + ["IMU", "run"],
}


@pytest.fixture(scope="module")
def blueprints(tmp_path_factory):
    """An (empty) recording of each kind, as RunRecorder writes it: kind -> its blueprint read back."""
    d = tmp_path_factory.mktemp("kinds")
    out = {}
    for kind in KINDS:
        with RunRecorder(d / f"{kind}.rrd", kind=kind):
            pass
        out[kind] = read_blueprint(d / f"{kind}.rrd")
    return out


# ---------------------------------------------------------------------------- application ids
def test_one_application_id_per_kind(blueprints, tmp_path):
    """The viewer keeps one active blueprint per application id: each kind has its own, for its
    recording and its blueprint alike."""
    assert {k: bp.application_id for k, bp in blueprints.items()} == {k: f"ins-testbed-{k}" for k in KINDS}
    assert len(set(APPLICATION_IDS.values())) == len(KINDS)
    path = tmp_path / "x.rrd"
    with RunRecorder(path, kind="montecarlo"):
        pass
    assert load_recording(path).application_id == "ins-testbed-montecarlo"


def test_kind_follows_the_blueprint(tmp_path):
    """``detect --rrd`` hands RunRecorder the detectors' blueprint (no kind): the recording is a detect one."""
    path = tmp_path / "d.rrd"
    with RunRecorder(path, blueprint=default_blueprint(detectors=DETECTORS, alignment=False)) as r:
        assert r.kind == "detect"
    assert load_recording(path).application_id == "ins-testbed-detect"
    with pytest.raises(ValueError, match="'nav' is not one of align, detect"):
        RunRecorder(tmp_path / "e.rrd", kind="nav")


def test_align_rrd_is_an_align_recording(tmp_path, capsys):
    path = tmp_path / "a.rrd"
    assert main(["align", "--duration", "1", "--settle", "0", "--rrd", str(path)]) == 0
    assert read_blueprint(path).application_id == "ins-testbed-align"
    assert summarize(path)["kind"] == "align"


# ---------------------------------------------------------------------------- the layout
@pytest.mark.parametrize("kind", KINDS)
def test_tabs_per_kind(blueprints, kind):
    bp = blueprints[kind]
    assert list(bp.tabs()) == TABS[kind]
    assert bp.active_tab() == TABS[kind][0]
    # Left: the 3D scene over the events (a recorded log has no scene: the events alone).
    first = [v.cls for v in bp.views_in(bp.root())][:2]
    assert first == (["TextLog", "TimeSeries"] if kind == "align-log" else ["3D", "TextLog"])


@pytest.mark.parametrize("kind", KINDS)
def test_every_plot_spans_the_whole_run(blueprints, kind):
    """Plots and state lanes show the run from its start to its end, not a window around the time cursor."""
    timed = [v for v in blueprints[kind].views.values() if v.cls in ("TimeSeries", "StateTimeline")]
    assert len(timed) >= 5
    assert {v.time_axis for v in timed} == {("infinite", "infinite")}, [(v.name, v.time_axis) for v in timed]


@pytest.mark.parametrize("kind", KINDS)
def test_opens_at_the_end_with_side_panels_collapsed(blueprints, kind):
    import rerun.blueprint.components as bc

    panels = blueprints[kind].panels
    assert panels["time_panel"]["play_state"] == bc.PlayState.Following.value  # at the end, not playing from 0
    assert panels["time_panel"]["timeline"] == "sim_time"
    collapsed = bc.PanelState.Collapsed.value
    assert panels["blueprint_panel"]["state"] == panels["selection_panel"]["state"] == collapsed
    assert panels["time_panel"]["state"] == collapsed


def test_imu_tab(blueprints):
    """The IMU tab: the 0/1 flags as state lanes (one row each), the rate, the specific force's x, y and
    its z in separate plots (z ~ 9.8 m/s^2 would flatten x and y), the energy on a log10 scale."""
    views = blueprints["align"].views_in(blueprints["align"].tabs()["IMU"])
    assert [(v.cls, v.origin) for v in views] == [
        ("StateTimeline", "/"),
        ("TimeSeries", "imu/rate_deg_h"),
        ("TimeSeries", "imu/specific_force_m_s2"),
        ("TimeSeries", "imu/specific_force_m_s2"),
        ("TimeSeries", "truth/log10_energy_j"),
    ]
    assert views[0].contents == ["/truth/still", "/truth/disturbed", "/align/window/accepted"]
    assert views[2].visible_series == [True, True, False] and views[3].visible_series == [False, False, True]
    assert "deg/h" in views[1].name


def test_detector_tab(blueprints):
    """detect: the truth beside each detector's decisions as state lanes, then one log10 plot per detector."""
    views = blueprints["detect"].views_in(blueprints["detect"].tabs()["stillness detectors"])
    assert views[0].cls == "StateTimeline"
    assert views[0].contents == ["/truth/still", *(f"/detect/{n}/still" for n in DETECTORS)]
    assert [v.origin for v in views[1:]] == [f"detect/{n}/log10" for n in DETECTORS]


def test_episode_tabs(blueprints):
    views = blueprints["align-timing"].views_in(blueprints["align-timing"].tabs()["agent"])
    assert views[0].cls == "StateTimeline" and views[0].contents == [
        "/truth/still",
        "/truth/disturbed",
        "/agent/action",
    ]
    assert [v.origin for v in views[1:]] == ["agent/collected_s", "agent/reward", "agent/return"]
    bp = default_blueprint(kind="align-timing", obs_names=SUMMARY_FEATURES)
    assert bp.kind == "align-timing"


def test_events_view_hides_the_entity_path(blueprints):
    (events,) = [v for v in blueprints["align"].views.values() if v.cls == "TextLog"]
    assert events.origin == "events"
    assert events.text_log_columns == [(1, False), (2, True), (3, True)]  # EntityPath hidden; LogLevel, Body


# ---------------------------------------------------------------------------- the recorded data
def _tiny_run(path, **recorder_kwargs):
    """Two seconds of the parked vehicle, recorded with a named event."""
    tb = ParkedVehicle(chunk_s=0.5)
    with RunRecorder(path, **recorder_kwargs) as r:
        r.log_static({"command": "align", "site": {"lat_deg": 50.0}}, "navigation")
        r.log_scene_geometry(tb.model)
        r.schedule_events([(0.75, 0.8, "door fl slam, 37.5 N s")])
        for chunk in tb.stream(2.0):
            r.log_chunk(chunk)
    return tb


def test_increments_only_when_asked(verify_rrd, tmp_path):
    plain, full = tmp_path / "plain.rrd", tmp_path / "full.rrd"
    _tiny_run(plain)
    tb = _tiny_run(full, include_increments=True)
    increments = {"/imu/dtheta_rad", "/imu/dvel_m_s", "/imu/saturated"}
    assert not increments & set(load_recording(plain).entity_paths)
    r = load_recording(full)
    assert increments <= set(r.entity_paths)
    verify_rrd(full)
    _, dtheta = r.temporal("imu/dtheta_rad", "Scalars:scalars")
    _, rate = r.temporal("imu/rate_deg_h", "Scalars:scalars")
    np.testing.assert_allclose(dtheta / tb.dt_out, np.radians(rate) / 3600.0, rtol=1e-12, atol=0)


def test_flags_are_state_lanes(tmp_path):
    """The stillness truth goes in as states at its changes only, beside the 0/1 scalars."""
    path = tmp_path / "s.rrd"
    _tiny_run(path)
    r = load_recording(path)
    t, still = r.temporal("truth/still", "Scalars:scalars")
    ts, states = r.temporal("truth/still", "StateChange:state")
    flag = still[:, 0].astype(bool)
    change = np.flatnonzero(np.diff(np.concatenate([[not flag[0]], flag])))
    np.testing.assert_allclose(ts, t[change], atol=1e-9)
    assert states == ["still" if flag[i] else "moving" for i in change]
    assert r.static("truth/still", "StateConfiguration:values") == ["still", "moving"]


def test_scenario_and_result_documents(tmp_path):
    path = tmp_path / "doc.rrd"
    _tiny_run(path)
    doc = load_recording(path).static("meta/scenario", "TextDocument:text")
    assert doc.startswith(f"# ins-testbed {version()}: alignment run")
    # The navigation preset's datasheet figures (models/imu/presets/navigation.toml) in one table.
    assert "| white noise (ARW, VRW) | 0.002 deg/sqrt(h) | 5 ug/sqrt(Hz) |" in doc
    assert "| turn-on bias | 0.003 deg/h | 25 ug |" in doc
    assert "| 0.750 | 0.800 | door fl slam, 37.5 N s |" in doc
    assert '"lat_deg": 50.0' in doc  # and the scenario's JSON at the end


def _rows(path) -> dict:
    """Every (entity, component) of a recording: its static value, or its times and values sorted by time."""
    r = load_recording(path)
    out = {}
    for entity, batches in r.batches.items():
        comps = {n for _, rb in batches for n in rb.schema.names if ":" in n}
        for c in comps:
            if any(s and c in rb.schema.names for s, rb in batches):
                out[entity, c, "static"] = repr(r.static(entity, c))
            if any(not s and c in rb.schema.names and "sim_time" in rb.schema.names for s, rb in batches):
                t, v = r.temporal(entity, c)
                out[entity, c, "sim_time"] = (t.tolist(), v.tolist() if isinstance(v, np.ndarray) else repr(v))
    return out


@pytest.mark.parametrize("max_rows", [None, 250])
def test_compaction_keeps_every_row(tmp_path, max_rows):
    """Compaction on close rewrites the same rows in fewer chunks, with the application id,
    recording id and default blueprint kept; so does compaction in groups of at most 250 rows, each
    entity's chunks merged two by two (400 samples sent in chunks of 100: groups of 200 rows)."""
    from rerun.chunk import OptimizationProfile, RrdReader

    raw = tmp_path / "raw.rrd"
    _tiny_run(raw, compact=False, **({} if max_rows is None else {"flush_every_s": 0.0}))
    compacted = tmp_path / "compacted.rrd"
    shutil.copy(raw, compacted)
    profile = None if max_rows is None else OptimizationProfile(max_rows=max_rows, max_bytes=2**20)
    compact_rrd(compacted, default_blueprint(), profile=profile)

    a, b = RrdReader(raw), RrdReader(compacted)
    assert a.recordings() == b.recordings() and len(b.blueprints()) == 1
    assert len(b.stream().to_chunks()) < len(a.stream().to_chunks())
    if max_rows is not None:
        sizes = [
            c.num_rows
            for c in b.stream().to_chunks()
            if c.entity_path == "/imu/specific_force_m_s2" and not c.is_static
        ]
        assert sizes == [200, 200]
    rows = _rows(raw)
    assert len(rows) > 30 and _rows(compacted) == rows


def test_compaction_failure_leaves_the_file_as_written(verify_rrd, tmp_path, monkeypatch):
    from ins_testbed.envs.recording import writer

    def fail(path, blueprint=None):
        raise OSError("disk full")

    monkeypatch.setattr(writer, "compact_rrd", fail)
    path = tmp_path / "kept.rrd"
    with pytest.warns(UserWarning, match="kept.rrd left as written .not compacted.: disk full"):
        _tiny_run(path, compact=True)  # compaction on close is asked for (RunRecorder's default is not to)
    verify_rrd(path)
    assert load_recording(path).times("imu/rate_deg_h").size == 400


# ---------------------------------------------------------------------------- a gym episode
ACTIONS = [0, 1, 1, 0, 1, 2]
OBS = np.arange(len(ACTIONS) * 3, dtype=float).reshape(-1, 3) / 7.0
NAMES = ("shoe", "rate_std", "time_used")


@pytest.fixture(scope="module")
def fake_episode(tmp_path_factory):
    """A fake episode driven through the recorder as the gym env drives it: start_episode, the
    simulated chunks, one log_agent_step per decision (every 0.5 s after 0.5 s settling), log_episode_end."""
    path = tmp_path_factory.mktemp("episode") / "episode.rrd"
    tb = ParkedVehicle(imu="navigation", chunk_s=0.5)
    scenario = {"site": {"lat_deg": 50.0, "azimuth_deg": 37.0}, "settle": 0.5, "seed": 0, "scenario": "fake"}
    with RunRecorder(path, blueprint=default_blueprint(kind="align-timing", obs_names=NAMES)) as r:
        r.start_episode(
            scenario,
            "navigation",
            tb.model,
            [(1.2, 1.23, "door fl slam, 37.5 N s")],
            decision_s=0.5,
            env={"max_time_s": 3.0},
        )
        for chunk in tb.stream(0.5):
            r.log_chunk(chunk)
        for k, action in enumerate(ACTIONS):
            for chunk in tb.stream(0.5):
                r.log_chunk(chunk)
            terms = {"time": -0.0025, "accuracy": -0.5 if action == 2 else 0.0}
            r.log_agent_step(
                tb.time, action, terms, OBS[k], NAMES, collected_s=0.5 * sum(a == 1 for a in ACTIONS[: k + 1])
            )
        r.log_episode_end({"azimuth_error_arcsec": 12.34, "terminated": True, "truncated": False})
    return path


def test_episode_holds_actions_and_rewards_as_scalars(verify_rrd, fake_episode):
    verify_rrd(fake_episode)
    r = load_recording(fake_episode)
    t_dec = 0.5 + 0.5 * np.arange(1, len(ACTIONS) + 1)
    t, action = r.temporal("agent/action", "Scalars:scalars")
    np.testing.assert_allclose(t, t_dec, atol=1e-9)
    assert action[:, 0].tolist() == ACTIONS
    _, reward = r.temporal("agent/reward", "Scalars:scalars")
    assert r.static("agent/reward", "SeriesLines:names") == ["time", "accuracy", "total"]
    np.testing.assert_allclose(reward[:, 0], -0.0025)
    np.testing.assert_allclose(reward[:, 1], [0, 0, 0, 0, 0, -0.5])
    np.testing.assert_allclose(reward[:, 2], reward[:, 0] + reward[:, 1])
    _, ret = r.temporal("agent/return", "Scalars:scalars")
    np.testing.assert_allclose(ret[:, 0], np.cumsum(reward[:, 2]))
    _, collected = r.temporal("agent/collected_s", "Scalars:scalars")
    assert collected[:, 0].tolist() == [0.0, 0.5, 1.0, 1.0, 1.5, 1.5]
    for k, name in enumerate(NAMES):
        _, obs = r.temporal(f"agent/observation/{name}", "Scalars:scalars")
        np.testing.assert_array_equal(obs[:, 0], OBS[:, k])
    # The action's lane covers the stretch it is about: (t - 0.5 s, t], a state change where it changes.
    ts, states = r.temporal("agent/action", "StateChange:state")
    np.testing.assert_allclose(ts, t_dec[[0, 1, 3, 4, 5]] - 0.5, atol=1e-9)
    assert states == ["skip", "collect", "skip", "collect", "finish"]
    assert r.any_values("agent/result")["azimuth_error_arcsec"] == 12.34


def test_episode_events_are_the_scenario_not_the_agent(fake_episode):
    """The agent's decisions are scalars, not text lines: the events are the scenario's (at their times,
    WARN as in align), the truth's and the episode's end."""
    events = summarize(fake_episode)["events"]
    texts = [e[2] for e in events]
    assert not any(x.startswith("agent") for x in texts)
    assert (1.2, "WARN", "door fl slam, 37.5 N s: starts") in [(round(a, 6), b, c) for a, b, c in events]
    assert texts[-1].startswith("episode ends after 6 steps")


def test_review_summarises_an_episode(fake_episode, capsys):
    assert main(["review", str(fake_episode)]) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert first.endswith(f"ins-testbed {version()} (Rerun {__import__('rerun').__version__}), align-timing")
    assert "gym episode: lat 50 deg, vehicle azimuth 37 deg" in out and "a decision every 0.5 s" in out
    assert (
        "agent: 6 steps (2 skip, 3 collect, 1 finish), 1.5 s collected; return -0.515 (time -0.015, accuracy -0.5)"
        in out
    )
    assert "episode result: azimuth error +12.3400 arcsec, terminated (finish) at 3.500 s" in out
    s = summarize(fake_episode)
    assert s["kind"] == "align-timing" and s["episode"]["actions"] == {"skip": 2, "collect": 3, "finish": 1}
    doc = load_recording(fake_episode).static("meta/result", "TextDocument:text")
    assert doc.startswith("# Episode result") and "azimuth error +12.3400 arcsec" in doc
    scenario = json.loads(load_recording(fake_episode).static("/__properties/ins_testbed", "scenario_json"))
    assert scenario["command"] == "align-timing" and scenario["env"] == {"decision_s": 0.5, "max_time_s": 3.0}


def test_unfinished_episode(tmp_path, capsys):
    path = tmp_path / "cut.rrd"
    with RunRecorder(path, kind="align-timing") as r:
        r.start_episode({"settle": 0.0}, "ideal", decision_s=0.5)
        r.log_agent_step(0.5, 1, {"time": -0.1}, [0.0], ["x"])
    assert main(["review", str(path)]) == 0
    out = capsys.readouterr().out
    assert "agent: 1 steps (0 skip, 1 collect, 0 finish)" in out
    assert "episode result: none recorded (the episode did not finish)" in out


def test_agent_step_refusals(tmp_path):
    with RunRecorder(tmp_path / "r.rrd", kind="align-timing") as r:
        with pytest.raises(RuntimeError, match="start_episode"):
            r.log_agent_step(0.5, 0, {"time": 0.0}, [1.0], ["x"])
        r.start_episode({}, "ideal", decision_s=0.5)
        with pytest.raises(ValueError, match="2 observation values for 1 names"):
            r.log_agent_step(0.5, 0, {"time": 0.0}, [1.0, 2.0], ["x"])
        with pytest.raises(ValueError, match="action 3 is not an index"):
            r.log_agent_step(0.5, 3, {"time": 0.0}, [1.0], ["x"])
        r.log_agent_step(0.5, 0, {"time": 0.0}, [1.0], ["x"])
        with pytest.raises(ValueError, match="reward terms"):
            r.log_agent_step(1.0, 0, {"time": 0.0, "other": 1.0}, [1.0], ["x"])


def test_episode_run_tab_reads_as_review(tmp_path, fake_episode):
    """The run tab's result document counts the steps per action and the time collected, as ``review`` does."""
    from ins_testbed.envs.recording.text import episode_lines

    r = load_recording(fake_episode)
    doc = r.static("meta/result", "TextDocument:text")
    review = episode_lines(summarize(fake_episode)["episode"])[0]
    assert review in doc
    counts = ", ".join(f"{ACTIONS.count(i)} {name}" for i, name in enumerate(("skip", "collect", "finish")))
    assert f"agent: {len(ACTIONS)} steps ({counts}), 1.5 s collected" in doc


def test_scenario_events_heading_counts_the_events_shown(tmp_path):
    """Events scheduled past the end of the recording are counted apart, not listed as if shown."""
    path = tmp_path / "short.rrd"
    tb = ParkedVehicle(imu="navigation", chunk_s=0.5)
    scenario = {"site": {"lat_deg": 50.0, "azimuth_deg": 37.0}, "settle": 0.5, "seed": 0, "scenario": "fake"}
    with RunRecorder(path, blueprint=default_blueprint(kind="align-timing", obs_names=NAMES)) as r:
        r.start_episode(
            scenario,
            "navigation",
            tb.model,
            [(0.2, 0.3, "door fl slam"), (50.0, 51.0, "boot lid slam")],
            decision_s=0.5,
        )
        for chunk in tb.stream(1.0):
            r.log_chunk(chunk)
    rec = load_recording(path)
    doc = rec.static("meta/scenario", "TextDocument:text")
    shown = [e for e in summarize(path)["events"] if "slam" in e[2]]
    assert len({e[2].rsplit(":", 1)[0] for e in shown}) == 1
    assert "## Scenario events (1)" in doc and "door fl slam" in doc
    assert "boot lid slam" not in doc and "1 more scheduled after the recording ends" in doc


def test_a_blueprint_made_otherwise_is_kept_on_close(tmp_path):
    """Only :func:`default_blueprint`'s blueprints are laid out again on close; a RunBlueprint made of other
    views (no ``args``) is written as given."""
    import rerun.blueprint as rrb

    from ins_testbed.envs.recording.blueprint import RunBlueprint

    path = tmp_path / "own.rrd"
    own = RunBlueprint("detect", rrb.Horizontal(rrb.TextLogView(origin="events", name="only the events")))
    assert own.args is None
    with RunRecorder(path, blueprint=own) as r:
        r.log_events([1.0], ["x"])
    bp = read_blueprint(path)
    assert bp.application_id == "ins-testbed-detect"
    assert [v.name for v in bp.views.values()] == ["only the events"]


@pytest.mark.parametrize("first_arcsec", [5.0, 50_000.0])
def test_the_title_says_clipped_only_where_values_leave_the_range(tmp_path, first_arcsec):
    """Estimates that converge from far off are clipped by the y range the converged ones fill, and the
    plot's title says so; estimates that stay inside it leave the title alone."""
    path = tmp_path / "c.rrd"
    t = np.arange(1.0, 41.0)
    err = np.where(t <= 5, first_arcsec, 5.0 * np.cos(t)) / 206264.80624709636  # rad
    zeros = {q: np.zeros(t.size) for q in ("latitude", "azimuth", "roll", "pitch")}
    with RunRecorder(path) as r:
        r.log_estimates(t, {**zeros, "azimuth": err}, zeros, {q: np.full(t.size, 1e-6) for q in zeros})
    views = read_blueprint(path).views_in(read_blueprint(path).tabs()["alignment errors: coarse"])
    (azimuth,) = [v for v in views if v.name.startswith("azimuth ")]
    assert ("first estimates clipped" in azimuth.name) == (first_arcsec > 1000)
    assert azimuth.y_range is not None and azimuth.y_range[0][1] < 1000


def test_imu_plots_get_y_ranges_the_viewer_labels(tmp_path):
    """The rate and the z force's offset from 1 g get a y range over every value written, a few round
    steps (the viewer showed only "0" on an automatic range of a few mg)."""
    path = tmp_path / "imu.rrd"
    t = np.arange(1, 201) * 0.005
    rate = np.zeros((t.size, 3))
    rate[50, 0] = 30.0 * 4.84813681109536e-06  # 30 deg/h
    force = np.tile([0.0, 0.0, 9.80665], (t.size, 1))
    force[80, 2] += 0.02 * 9.80665  # +20 mg
    with RunRecorder(path) as r:
        r.log_imu(t, rate, force)
    views = {v.origin: v for v in read_blueprint(path).views_in(read_blueprint(path).tabs()["IMU"])}
    ((lo, hi),) = views["imu/rate_deg_h"].y_range
    assert lo < 0 < 30 < hi <= 200
    ((lo, hi),) = views["imu/specific_force_z_mg"].y_range
    assert lo < 0 < 20 < hi <= 200
