"""The store on SQLite and PostgreSQL: round trip, idempotence, per-chunk rollback."""

# ruff: noqa: E402  (conftest_db is registered for assertion rewriting before its import)

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest

pytest.register_assert_rewrite("conftest_db")  # before it is imported here

from alembic.script import ScriptDirectory
from conftest_db import (
    BACKENDS,
    K1,
    K2,
    K3,
    configuration,
    hand_result,
    kit,
    rectangle,
    result_of,
)
from sqlalchemy import Engine, func, select, text
from sqlalchemy.orm import Session
from synthetic import synthetic_configurations

from db import ingest, migrate
from db.engine import make_engine
from db.ingest import ingest_chunk, ingest_chunks
from db.keys import kit_hash, revision_hash, theta_code
from db.models import ConfigurationRow, LayoutRow, MetricRow, PartRevisionRow, RunRow
from db.queries import fixture_counts, integrity_problems
from db.reads import stored_result
from db.store import (
    Metric,
    delete_part_revision,
    find_completed_run,
    finish_run,
    open_store,
    prepare_metric_arrays,
    prepare_metrics,
    register_kit,
    register_part_revision,
    start_run,
    store_metrics,
    store_result,
)
from enumerator.model import parse_kit
from fixvise.errors import IngestError, StoreError, StoreURLError
from fixvise.settings import DATABASE_URL_VAR, default_database_url, load_settings

pytest_plugins = ["conftest_db"]


def _run(db_session: Session, name: str = "bracket") -> tuple[int, int, int]:
    rev = register_part_revision(db_session, rectangle(name))
    kit_id = register_kit(db_session, kit())
    return rev.id, kit_id, start_run(db_session, rev.id, kit_id)


def _count(db_session: Session, model: Any) -> int:
    return int(db_session.scalar(select(func.count()).select_from(model)) or 0)


# ----------------------------------------------------------------- pure parts


def test_theta_code_folds_minus_pi() -> None:
    assert theta_code(math.pi) == 3141593
    assert theta_code(-math.pi + 1e-8) == 3141593
    assert theta_code(0.1234564) == 123456
    assert theta_code(-0.1234566) == -123457


def test_content_hashes() -> None:
    a = parse_kit({"lx": 25, "ly": 25, "radii": [1.0, 0.75]})
    b = parse_kit({"lx": 25.0, "ly": 25.0, "radii": [0.75, 1.0], "sigma_min": 25})
    assert kit_hash(a) == kit_hash(b)
    assert kit_hash(a) != kit_hash(parse_kit({"lx": 25, "ly": 25, "radii": [1.0]}))
    assert revision_hash(rectangle("a")) == revision_hash(rectangle("b"))  # not the name
    assert revision_hash(rectangle("a")) != revision_hash(rectangle("a", w=101))


def test_settings_precedence() -> None:
    assert load_settings({}).store.database_url == default_database_url()
    assert default_database_url().startswith("sqlite:///")
    env = {DATABASE_URL_VAR: "sqlite:///x.db"}
    assert load_settings(env).store.database_url == "sqlite:///x.db"
    assert load_settings(env, database_url="sqlite:///y.db").store.database_url == "sqlite:///y.db"


def test_unsupported_urls() -> None:
    with pytest.raises(StoreURLError, match="psycopg 3"):
        make_engine("postgresql+psycopg2://u@h/d")
    with pytest.raises(StoreURLError, match="unsupported"):
        make_engine("mysql://u@h/d")


def test_validation_names_configuration_and_field() -> None:
    good = configuration(K1, 0.5)
    cases = [
        ({**good, "type": "II"}, "does not match key"),
        ({**good, "theta": float("nan")}, "theta must be finite"),
        ({**good, "theta": 4.0}, "outside"),
        ({**good, "x": "1.0"}, "x must be a number"),
        ({**good, "key": "L:0,0|R:"}, "layout key"),
        ({**good, "pegs": good["pegs"][:3]}, "4 pegs"),
        ({**good, "u": [0.1, 0.2]}, "u must be a list of 4"),
        ({**good, "lambda": [1, 2, 3, float("inf")]}, r"lambda\[3\] must be finite"),
        ({**good, "pegs": [{**good["pegs"][0], "radius": 0.5}, *good["pegs"][1:]]}, "match key"),
        ({**good, "pegs": [{**good["pegs"][0], "edge": -1}, *good["pegs"][1:]]}, "edge"),
    ]
    for bad, message in cases:
        with pytest.raises(IngestError, match=message) as exc:
            ingest.prepare_chunk([good, good, bad], first_index=10)
        assert "configuration 12" in str(exc.value)


# ----------------------------------------------------------------- unit (rolled back)


def test_round_trip(db_session: Session) -> None:
    part = rectangle("bracket")
    result = hand_result(part)
    rev_id, kit_id, run_id = _run(db_session)
    stats = ingest_chunk(db_session, run_id, copy.deepcopy(result["configurations"]))
    assert (stats.received, stats.inserted, stats.layouts_inserted) == (5, 5, 3)
    info = finish_run(db_session, run_id, expected=fixture_counts(db_session, rev_id, kit_id))
    assert info.status == "completed"
    assert info.counts is not None and info.counts.to_dict() == result["counts"]
    assert stored_result(db_session, rev_id, kit_id).to_spec() == result
    assert integrity_problems(db_session).ok


def test_pose_and_pattern_columns(db_session: Session) -> None:
    rev_id, kit_id, run_id = _run(db_session)
    ingest_chunk(db_session, run_id, [configuration(K3, -0.5, u=[0.1, 0.2, 0.3, 0.4])])
    lay = db_session.scalars(select(LayoutRow)).one()
    assert (lay.key, lay.type, lay.kit_id) == (K3, "II", kit_id)
    assert (lay.p3_i, lay.p3_j, lay.p3_r, lay.p4_i, lay.p4_j) == (1, 2, 750000, 0, 1)
    row = db_session.scalars(select(ConfigurationRow)).one()
    assert (row.theta_urad, row.theta, row.part_revision_id) == (-500000, -0.5, rev_id)
    assert (row.e1, row.e4, row.u3, row.lambda1) == (0, 3, 0.3, None)


def test_idempotent_reingest(db_session: Session) -> None:
    configs = synthetic_configurations(300, seed=3)
    _, _, run_id = _run(db_session)
    first = ingest_chunk(db_session, run_id, configs)
    before = (_count(db_session, ConfigurationRow), _count(db_session, LayoutRow))
    again = ingest_chunk(db_session, run_id, configs)
    assert first.inserted == 300 and again.inserted == 0 and again.layouts_inserted == 0
    assert (_count(db_session, ConfigurationRow), _count(db_session, LayoutRow)) == before
    # overlapping chunk, and duplicates within one chunk
    half = ingest_chunk(db_session, run_id, configs[150:] + configs[:10] + configs[:10])
    assert half.inserted == 0
    assert _count(db_session, ConfigurationRow) == 300


def test_same_pose_rounds_to_one_configuration(db_session: Session) -> None:
    _, _, run_id = _run(db_session)
    st = ingest_chunk(db_session, run_id, [configuration(K1, 0.3), configuration(K1, 0.3 + 2e-7)])
    assert st.inserted == 1
    pair = [configuration(K1, math.pi), configuration(K1, -3.14159265)]
    st = ingest_chunk(db_session, run_id, pair)
    assert st.inserted == 1  # -pi folds onto pi


def test_peg_order_is_normalised_with_u_and_lambda(db_session: Session) -> None:
    rev_id, kit_id, run_id = _run(db_session)
    c = configuration(K2, 0.7, u=[0.1, 0.2, 0.3, 0.4], **{"lambda": [1.0, 2.0, 3.0, 4.0]})
    shuffled = copy.deepcopy(c)
    order = [3, 0, 2, 1]
    shuffled["pegs"] = [c["pegs"][q] for q in order]
    shuffled["u"] = [c["u"][q] for q in order]
    shuffled["lambda"] = [c["lambda"][q] for q in order]
    ingest_chunk(db_session, run_id, [shuffled])
    assert stored_result(db_session, rev_id, kit_id).to_spec()["configurations"] == [c]


def test_bad_configuration_stores_nothing(db_session: Session) -> None:
    _, _, run_id = _run(db_session)
    configs = synthetic_configurations(50, seed=4)
    configs[25] = {**configs[25], "gap_x": None}
    with pytest.raises(IngestError, match="configuration 25: gap_x"):
        ingest_chunk(db_session, run_id, configs)
    assert _count(db_session, ConfigurationRow) == 0 and _count(db_session, LayoutRow) == 0


def test_chunk_failing_half_way_rolls_back(
    db_session: Session, monkeypatch: pytest.MonkeyPatch
) -> None:
    _, _, run_id = _run(db_session)
    kept = ingest_chunk(db_session, run_id, synthetic_configurations(20, seed=5))
    assert kept.inserted == 20

    def boom(conn: Any) -> None:  # after both merges: layouts and configurations written
        assert _count(db_session, ConfigurationRow) > 20
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(ingest, "_clear_staging", boom)
    with pytest.raises(RuntimeError, match="disk on fire"):
        ingest_chunk(db_session, run_id, synthetic_configurations(40, seed=6))
    assert _count(db_session, ConfigurationRow) == 20
    layouts = db_session.scalar(select(func.count(func.distinct(ConfigurationRow.layout_id))))
    assert _count(db_session, LayoutRow) == layouts


def test_unknown_run(db_session: Session) -> None:
    with pytest.raises(IngestError, match="run 999999 does not exist"):
        ingest_chunk(db_session, 999999, [configuration(K1, 0.1)])


def test_register_is_idempotent_and_tracks_current_revision(db_session: Session) -> None:
    a = register_part_revision(db_session, rectangle("p"))
    b = register_part_revision(db_session, rectangle("p", w=120))
    c = register_part_revision(db_session, rectangle("p"))
    assert a.created and b.created and not c.created and a.id == c.id != b.id
    from db.queries import current_revision_id

    assert current_revision_id(db_session, "p") == a.id
    assert register_kit(db_session, kit()) == register_kit(db_session, kit())


def test_metrics(db_session: Session) -> None:
    _, _, run_id = _run(db_session)
    ingest_chunk(db_session, run_id, [configuration(K1, 0.1)])
    cid = db_session.scalars(select(ConfigurationRow.id)).one()
    m = [
        Metric(cid, "F_ball", 2.5, None, [1.0, 0.0, 0.0], [0.1, 0.2, 0.3, 0.4]),
        Metric(cid, "F_task", 3.5, {"mu": 0.2, "wrenches": [[1, 0, 0]]}),
    ]
    assert store_metrics(db_session, m) == 2
    assert store_metrics(db_session, m) == 0
    assert store_metrics(db_session, prepare_metrics(m)) == 0
    db_session.expire_all()
    rows = {r.name: r for r in db_session.scalars(select(MetricRow))}
    assert set(rows) == {"F_ball", "F_task"}
    ball, task = rows["F_ball"], rows["F_task"]
    assert (ball.value, ball.params, ball.worst_wrench) == (2.5, {}, [1.0, 0.0, 0.0])
    assert ball.contact_forces == [0.1, 0.2, 0.3, 0.4]
    assert task.params == {"mu": 0.2, "wrenches": [[1, 0, 0]]}
    assert task.worst_wrench is None and task.contact_forces is None
    # the same parameters in another key order are the same metric
    again = Metric(cid, "F_task", 9.0, {"wrenches": [[1, 0, 0]], "mu": 0.2})
    assert store_metrics(db_session, [again]) == 0
    assert store_metrics(db_session, prepare_metrics([Metric(cid, "F_com", 1.0)])) == 1


def test_metric_arrays_prepare_the_same_rows() -> None:
    rng = np.random.default_rng(3)
    ids, vals = [5, 9, 11], rng.random(3)
    wrench, forces = rng.normal(size=(3, 3)), rng.random((3, 4))
    one = prepare_metric_arrays("F_com", ids, vals, wrench, forces)
    each = prepare_metrics(
        [
            Metric(c, "F_com", v, None, list(w), list(f))
            for c, v, w, f in zip(ids, vals, wrench, forces, strict=True)
        ]
    )
    assert one.rows == each.rows
    bare = prepare_metric_arrays("F_task", ids, vals, params={"mu": 0.2})
    assert (
        bare.rows
        == prepare_metrics(
            [Metric(c, "F_task", v, {"mu": 0.2}) for c, v in zip(ids, vals, strict=True)]
        ).rows
    )
    with pytest.raises(ValueError, match="metric 'F_com' of configuration 9, contact_forces"):
        prepare_metric_arrays("F_com", ids, vals, wrench, forces * [[1], [np.inf], [1]])
    with pytest.raises(ValueError, match="configuration 11: the value is NaN"):
        prepare_metric_arrays("F_com", ids, [1.0, 2.0, math.nan])


def test_metrics_bad_values_name_the_metric() -> None:
    with pytest.raises(ValueError, match="metric 'F_ball' of configuration 7: the value is NaN"):
        prepare_metrics([Metric(7, "F_ball", math.nan)])
    with pytest.raises(ValueError, match="configuration 7, worst_wrench: not all finite"):
        prepare_metrics([Metric(7, "F_ball", 1.0, None, [math.inf, 0.0, 0.0])])


def test_delete_part_revision(db_session: Session) -> None:
    rev_id, _, run_id = _run(db_session)
    ingest_chunk(db_session, run_id, synthetic_configurations(30, seed=8))
    delete_part_revision(db_session, rev_id)
    assert _count(db_session, ConfigurationRow) == 0
    assert _count(db_session, RunRow) == 0 and _count(db_session, PartRevisionRow) == 0


# ----------------------------------------------------------------- committed (own db)


def test_store_result_and_already_planned(fresh_url: str) -> None:
    part, k = rectangle("plate"), kit()
    result = hand_result(part)
    assert find_completed_run(fresh_url, part, k) is None
    with open_store(fresh_url) as store:
        out = store_result(store, part, k, result, chunk_size=2)
        assert not out.already_planned and out.inserted == 5
        assert out.run.status == "completed" and out.run.counts is not None
        assert out.run.counts.to_dict() == result["counts"]
        again = store_result(store, part, k, result)
        assert again.already_planned and again.run.id == out.run.id
        found = find_completed_run(store, part, k)
        assert found is not None and found.id == out.run.id
        # a changed part is a new revision: not planned
        assert find_completed_run(store, rectangle("plate", w=99), k) is None
        with store.session() as s:
            assert stored_result(s, out.revision_id, out.kit_id).to_spec() == result
    assert find_completed_run(fresh_url, part, k) is not None


def test_store_result_validates_everything_first(fresh_url: str) -> None:
    part, k = rectangle("plate"), kit()
    result = hand_result(part)
    result["configurations"][4]["pegs"][0]["jaw"] = "X"
    with pytest.raises(IngestError, match="configuration 4"):
        store_result(fresh_url, part, k, result, chunk_size=2)
    with open_store(fresh_url) as store, store.session() as s:
        assert _count(s, ConfigurationRow) == 0 and _count(s, RunRow) == 0
    other_kit = parse_kit({"lx": 20, "ly": 20, "radii": [1.0]})
    with pytest.raises(IngestError, match="not the kit given"):
        store_result(fresh_url, part, other_kit, hand_result(part))


def test_store_result_count_mismatch_fails_the_run(fresh_url: str) -> None:
    part, k = rectangle("plate"), kit()
    result = hand_result(part)
    result["counts"]["configurations"] += 1
    with pytest.raises(StoreError, match="differ"):
        store_result(fresh_url, part, k, result)
    assert find_completed_run(fresh_url, part, k) is None
    with open_store(fresh_url) as store, store.session() as s:
        assert s.scalars(select(RunRow.status)).all() == ["failed"]


def test_failed_chunk_on_engine_keeps_earlier_chunks(
    fresh_url: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    engine: Engine = make_engine(fresh_url)
    try:
        with Session(engine) as s, s.begin():
            _, _, run_id = _run(s)
        configs = synthetic_configurations(60, seed=9)
        calls = {"n": 0}
        real = ingest._clear_staging

        def second_fails(conn: Any) -> None:
            calls["n"] += 1
            if calls["n"] == 2:
                raise RuntimeError("half way")
            real(conn)

        monkeypatch.setattr(ingest, "_clear_staging", second_fails)
        with pytest.raises(RuntimeError, match="half way"):
            ingest_chunks(engine, run_id, [configs[:30], configs[30:]])
        with Session(engine) as s:
            assert _count(s, ConfigurationRow) == 30
            assert integrity_problems(s).ok
        monkeypatch.setattr(ingest, "_clear_staging", real)
        st = ingest_chunks(engine, run_id, [configs[:30], configs[30:]])
        assert (st.received, st.inserted) == (60, 30)
    finally:
        engine.dispose()


@pytest.fixture(params=BACKENDS)
def empty_url(request: pytest.FixtureRequest, tmp_path: Any) -> str:
    """A database nobody has used: a new SQLite file, or a new PostgreSQL database."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'empty.sqlite3'}"
    return request.getfixturevalue("empty_pg_url")  # type: ignore[no-any-return]


def test_open_store_initialises_an_empty_database(empty_url: str) -> None:
    with pytest.raises(StoreError, match="fixvise db upgrade"):
        open_store(empty_url, migrate_schema=False)  # only checks: still empty
    with open_store(empty_url) as store:
        assert migrate.current_revision(store.engine) == migrate.head_revision()
        out = store_result(store, rectangle("e"), kit(), hand_result(rectangle("e")))
        assert out.run.status == "completed"
    open_store(empty_url, migrate_schema=False).close()


def test_open_store_leaves_an_older_migration_alone(empty_url: str) -> None:
    revisions = [
        s.revision for s in ScriptDirectory.from_config(migrate.alembic_config()).walk_revisions()
    ]
    older = revisions[1]  # walk_revisions goes from head down
    migrate.upgrade(empty_url, older)
    with pytest.raises(StoreError, match=f"at migration {older}.*fixvise db upgrade"):
        open_store(empty_url)
    engine = make_engine(empty_url)
    try:
        assert migrate.current_revision(engine) == older
    finally:
        engine.dispose()


def test_open_store_refuses_a_database_with_other_tables(empty_url: str) -> None:
    engine = make_engine(empty_url)
    try:
        with engine.begin() as conn:
            conn.execute(text("CREATE TABLE someone_elses (x INTEGER)"))
    finally:
        engine.dispose()
    with pytest.raises(StoreError, match="tables but no fixvise migration"):
        open_store(empty_url)


def test_open_store_default_migrates(tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    url = default_database_url()
    assert str(tmp_path) in url
    with open_store() as store:
        assert store.engine.url.database is not None
        out = store_result(store, rectangle("d"), kit(), hand_result(rectangle("d")))
        assert out.run.status == "completed"
    assert find_completed_run(None, rectangle("d"), kit()) is not None


def test_units_conversion_in_stored_result(db_session: Session) -> None:
    from enumerator.model import parse_part

    part = parse_part({"name": "inch", "units": "in", "outer": [[0, 0], [4, 0], [4, 2], [0, 2]]})
    rev = register_part_revision(db_session, part)
    kit_id = register_kit(db_session, kit())
    run_id = start_run(db_session, rev.id, kit_id)
    ingest_chunk(db_session, run_id, [configuration(K1, 0.1)])
    out = stored_result(db_session, rev.id, kit_id).to_spec()
    assert out["units"] == "mm" and out["geometry"]["outer"][1] == pytest.approx([101.6, 0.0])


def test_result_of_helper_counts() -> None:
    r = result_of(rectangle("x"), kit(), [configuration(K1, 0.1), configuration(K3, 0.2)])
    assert r["counts"] == {"fixtures": 2, "type_i": 1, "type_ii": 1, "configurations": 2}


# ----------------------------------------------------------------- a real enumeration


@pytest.fixture(scope="module")
def real_result() -> tuple[Any, Any, dict[str, Any]]:
    """One real (small) enumeration with the reference enumerator: about 3 s."""
    from enumerator.model import parse_part
    from enumerator.reference import reference_work, run_reference_item
    from enumerator.result import collect
    from formats.spec8 import build_result

    part = parse_part({"name": "triangle", "outer": [[0, 0], [30, 0], [0, 20]]})
    k = parse_kit({"lx": 10, "ly": 10, "radii": [2.5], "nx": 4, "ny": 4})
    batches = (run_reference_item(part, k, item) for item in reference_work(part, k))
    result = build_result(part, k, collect(part, k, batches))
    assert result["counts"]["configurations"] > 10
    return part, k, result


def test_round_trip_of_a_real_enumeration(
    fresh_url: str, real_result: tuple[Any, Any, dict[str, Any]]
) -> None:
    part, k, result = real_result
    out = store_result(fresh_url, part, k, copy.deepcopy(result), chunk_size=7)
    assert out.run.status == "completed" and out.inserted == result["counts"]["configurations"]
    assert out.run.counts is not None and out.run.counts.to_dict() == result["counts"]
    with open_store(fresh_url) as store, store.session() as s:
        assert stored_result(s, out.revision_id, out.kit_id).to_spec() == result
    assert store_result(fresh_url, part, k, result).already_planned


def test_arrays_and_dicts_store_the_same_rows_and_the_read_has_their_ids(
    fresh_url: str, real_result: tuple[Any, Any, dict[str, Any]]
) -> None:
    """The enumerator's arrays and the same result as dicts (a file's) store equal rows;
    the store read gives each configuration its own row id."""
    from dataclasses import replace

    from db.queries import current_revision_id
    from formats.spec8 import from_spec

    part, k, result = real_result
    by_arrays, by_dicts = replace(part, name="by-arrays"), replace(part, name="by-dicts")
    shuffled = {**copy.deepcopy(result), "part": "by-dicts"}
    for c in shuffled["configurations"]:
        c["pegs"].reverse()  # another peg order: stored in the key's
    store_result(fresh_url, by_arrays, k, from_spec(result["configurations"]), chunk_size=5)
    store_result(fresh_url, by_dicts, k, shuffled, chunk_size=5)
    c = ConfigurationRow
    cols = [col for col in c.__table__.c if col.name not in ("id", "part_revision_id")]
    rows = []
    with open_store(fresh_url) as store, store.session() as s:
        for name in ("by-arrays", "by-dicts"):
            rev = current_revision_id(s, name)
            assert rev is not None
            rows.append(
                s.execute(
                    select(*cols)
                    .where(c.part_revision_id == rev)
                    .order_by(c.layout_id, c.theta_urad)
                ).all()
            )
            kit_id = s.scalar(select(c.kit_id).where(c.part_revision_id == rev).limit(1))
            assert kit_id is not None
            read = stored_result(s, rev, kit_id)
            ids = {
                (key, theta): cid
                for key, theta, cid in s.execute(
                    select(LayoutRow.key, c.theta, c.id)
                    .join(LayoutRow, LayoutRow.id == c.layout_id)
                    .where(c.part_revision_id == rev)
                )
            }
            assert read.configs.ids is not None
            want = [ids[(q, t)] for q, t in zip(read.configs.key, read.configs.theta, strict=True)]
            assert read.configs.ids.tolist() == want and len(set(want)) == len(want)
            geometry = {**result["geometry"], "name": name}
            assert read.to_spec() == {**result, "part": name, "geometry": geometry}
    assert rows[0] == rows[1] and len(rows[0]) == result["counts"]["configurations"]


def test_arrays_are_validated_as_dicts_are() -> None:
    """Arrays handed over directly (the pipeline's path) meet the same checks."""
    from dataclasses import replace

    from formats.spec8 import from_spec

    good = from_spec([configuration(K1, 0.1 * q) for q in range(5)])
    assert len(ingest.prepare_chunk(good).configs) == 5

    def with_(field: str, q: int, value: Any) -> Any:
        arr = getattr(good, field).copy()
        arr[q] = value
        return replace(good, **{field: arr})

    cases = [
        (with_("x", 3, float("nan")), "configuration 13: x must be finite"),
        (with_("gap_x", 1, float("inf")), "configuration 11: gap_x must be finite"),
        (with_("theta", 2, 3.5), "configuration 12: theta 3.5 is outside"),
        (with_("kind", 4, 2), "configuration 14: type 'II' does not match key"),
        (with_("edge", 0, [0, -1, 2, 3]), "configuration 10: peg edge -1"),
        (with_("radius", 3, [1.0, 1.0, 1.0, 1.0]), "configuration 13: pegs .* do not match key"),
        (with_("key", 2, "L:0,0|R:"), "configuration 12: layout key"),
    ]
    for bad, message in cases:
        with pytest.raises(IngestError, match=message):
            ingest.prepare_chunk(bad, first_index=10)
