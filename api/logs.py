"""The service's logs: one JSON object per line with ``SPM_LOG_FORMAT=json``, text otherwise.

Every line carries the id of the request it belongs to (``request_id``, from api.request_id;
``-`` outside a request). ``configure_logging`` routes the root logger and uvicorn's loggers
(``uvicorn.error``, ``uvicorn.access``) through one handler on stderr, so uvicorn's access line
of a request carries its id too. A JSON line has the members ``time`` (ISO 8601, UTC),
``level``, ``logger``, ``message``, ``request_id``, ``exception`` when there is one, and what a
call passed as ``extra``.
"""

from __future__ import annotations

import json
import logging
import sys
from datetime import UTC, datetime
from typing import Any, Literal

from api.request_id import current_request_id

__all__ = ["LOG_FORMATS", "JsonFormatter", "LogFormat", "RequestIdFilter", "configure_logging"]

LogFormat = Literal["text", "json"]
LOG_FORMATS: tuple[LogFormat, ...] = ("text", "json")
TEXT_FORMAT = "%(asctime)s %(levelname)s %(name)s [%(request_id)s] %(message)s"
UVICORN_LOGGERS = ("uvicorn", "uvicorn.error", "uvicorn.access")
SERVICE_LOGGER = "api"  # the service's own loggers: api.plan.service, api.drain, ...
_HANDLER_NAME = "spm-planner"
# The attributes every LogRecord has; anything else on a record came from ``extra``.
_STANDARD = set(vars(logging.makeLogRecord({}))) | {"message", "asctime", "request_id"}


class RequestIdFilter(logging.Filter):
    """Adds ``record.request_id``: the current request's id, or ``-``."""

    def filter(self, record: logging.LogRecord) -> bool:
        record.request_id = current_request_id() or "-"
        return True


class JsonFormatter(logging.Formatter):
    """One JSON object per record, on one line."""

    def format(self, record: logging.LogRecord) -> str:
        entry: dict[str, Any] = {
            "time": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname,
            "logger": record.name,
            "message": record.getMessage(),
            "request_id": getattr(record, "request_id", None) or current_request_id() or "-",
        }
        if record.exc_info:
            entry["exception"] = self.formatException(record.exc_info)
        entry.update((k, v) for k, v in vars(record).items() if k not in _STANDARD)
        return json.dumps(entry, default=str)


def configure_logging(log_format: LogFormat, level: int = logging.INFO) -> None:
    """Send the root logger and uvicorn's through one stderr handler of ``log_format``."""
    handler = logging.StreamHandler(sys.stderr)
    handler.set_name(_HANDLER_NAME)
    handler.addFilter(RequestIdFilter())
    formatter = JsonFormatter() if log_format == "json" else logging.Formatter(TEXT_FORMAT)
    handler.setFormatter(formatter)
    root = logging.getLogger()
    root.handlers = [h for h in root.handlers if h.get_name() != _HANDLER_NAME] + [handler]
    logging.getLogger(SERVICE_LOGGER).setLevel(level)  # other libraries keep their levels
    for name in UVICORN_LOGGERS:
        logger = logging.getLogger(name)
        logger.handlers = []
        logger.propagate = True  # to the root's handler
