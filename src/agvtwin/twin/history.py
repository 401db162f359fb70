"""The twin's history: every event, in order, in a database.

The twin's state is the fold of its events (:func:`agvtwin.twin.model.replay`), so storing the
events is storing the twin: ``agvtwin replay DB --at T`` rebuilds it as it was at time ``T``,
and a twin started on an existing database continues from its last event. Each batch of
events is one committed transaction, so a process that is killed loses nothing it had
recorded.

The default store is an embedded SQLite file in WAL mode (readers, such as a replay or the
GUI, do not block the writer); a ``postgresql://`` URL stores the same table in a PostgreSQL
server instead (through SQLAlchemy Core and psycopg).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from sqlalchemy import (
    Column,
    Float,
    Integer,
    MetaData,
    String,
    Table,
    Text,
    create_engine,
    event,
    func,
    insert,
    inspect,
    select,
)
from sqlalchemy.engine import Engine
from sqlalchemy.exc import SQLAlchemyError

from agvtwin.errors import AgvtwinError
from agvtwin.strict_json import dumps
from agvtwin.twin.events import Event, from_record, to_record

_META = MetaData()
EVENTS = Table(
    "twin_events",
    _META,
    Column("seq", Integer, primary_key=True, autoincrement=True),
    Column("t", Float, nullable=False, index=True),
    Column("type", String(40), nullable=False),
    Column("body", Text, nullable=False),
)
INFO = Table(
    "twin_info",
    _META,
    Column("key", String(80), primary_key=True),
    Column("value", Text, nullable=False),
)


class HistoryError(AgvtwinError):
    """The history database cannot be opened, read or written."""


def database_url(target: str) -> str:
    """The SQLAlchemy URL of a history: a ``postgresql://`` URL as it is (with the psycopg
    driver), anything else a SQLite file path."""
    if target.startswith(("postgresql://", "postgres://")):
        return "postgresql+psycopg://" + target.split("://", 1)[1]
    if target.startswith("postgresql+"):
        return target
    return f"sqlite:///{Path(target)}"


class History:
    """An event store (see the module docstring).

    Args:
        target: a SQLite file path (created if missing) or a ``postgresql://`` URL.
    """

    def __init__(self, target: str, create: bool = True) -> None:
        self.target = target
        url = database_url(target)
        if url.startswith("sqlite:///"):
            folder = Path(url.removeprefix("sqlite:///")).parent
            if not folder.is_dir():
                raise HistoryError(f"{target}: the folder {folder} does not exist; create it first")
        try:
            self.engine: Engine = create_engine(url)
            if url.startswith("sqlite"):
                event.listen(self.engine, "connect", _sqlite_pragmas)
            if create:
                _META.create_all(self.engine)
            elif not inspect(self.engine).has_table(EVENTS.name):
                raise HistoryError(
                    f"{target}: not an agvtwin history (no {EVENTS.name} table); "
                    "agvtwin simulate --db makes one"
                )
        except (SQLAlchemyError, ImportError) as exc:
            raise HistoryError(f"{target}: cannot open the history database ({_why(exc)})") from exc

    def append(self, events: Iterable[Event]) -> int:
        """Store events (one transaction); returns how many."""
        rows = [{"t": e.t, "type": type(e).__name__, "body": dumps(to_record(e))} for e in events]
        if rows:
            try:
                with self.engine.begin() as conn:
                    conn.execute(insert(EVENTS), rows)
            except SQLAlchemyError as exc:
                raise HistoryError(f"{self.target}: cannot store events ({_why(exc)})") from exc
        return len(rows)

    def events(self, until: float | None = None) -> Iterator[Event]:
        """The stored events in the order they were stored, up to time ``until``."""
        query = select(EVENTS.c.body).order_by(EVENTS.c.seq)
        if until is not None:
            query = query.where(EVENTS.c.t <= until)
        try:
            with self.engine.connect() as conn:
                for (body,) in conn.execute(query):
                    yield from_record(json.loads(body))
        except SQLAlchemyError as exc:
            raise HistoryError(f"{self.target}: cannot read events ({_why(exc)})") from exc

    def count(self) -> int:
        """Number of stored events."""
        try:
            with self.engine.connect() as conn:
                return int(conn.execute(select(func.count()).select_from(EVENTS)).scalar_one())
        except SQLAlchemyError as exc:
            raise HistoryError(f"{self.target}: cannot count events ({_why(exc)})") from exc

    def last_time(self) -> float | None:
        """The time of the last stored event (None: empty)."""
        try:
            with self.engine.connect() as conn:
                value = conn.execute(select(func.max(EVENTS.c.t))).scalar_one()
        except SQLAlchemyError as exc:
            raise HistoryError(f"{self.target}: cannot read events ({_why(exc)})") from exc
        return None if value is None else float(value)

    def info(self) -> dict[str, Any]:
        """What the twin noted about the run (scenario, options), as JSON values."""
        try:
            with self.engine.connect() as conn:
                rows = conn.execute(select(INFO.c.key, INFO.c.value)).all()
        except SQLAlchemyError as exc:
            raise HistoryError(f"{self.target}: cannot read the run's notes ({_why(exc)})") from exc
        return {k: json.loads(v) for k, v in rows}

    def set_info(self, **values: Any) -> None:
        """Note values about the run (replacing earlier ones)."""
        try:
            with self.engine.begin() as conn:
                for key, value in values.items():
                    conn.execute(INFO.delete().where(INFO.c.key == key))
                    conn.execute(insert(INFO), {"key": key, "value": dumps(value)})
        except SQLAlchemyError as exc:
            raise HistoryError(f"{self.target}: cannot note the run ({_why(exc)})") from exc

    def close(self) -> None:
        """Close the connections."""
        self.engine.dispose()


def _why(exc: BaseException) -> str:
    """The first line of what the database said (SQLAlchemy adds a paragraph and a link)."""
    reason = getattr(exc, "orig", None) or exc
    return str(reason).strip().splitlines()[0] if str(reason).strip() else type(exc).__name__


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")  # readers never block the writer
    # in WAL mode a commit survives the process being killed (a power cut may lose the last)
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.close()
