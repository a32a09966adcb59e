"""The HTTP shell over :class:`lutserve.Policy` (FastAPI): the app factory,
its routes, request models, the binary batch, metrics and tokens, reload
without downtime, and the web page. State lives on ``app.state``."""

from ._app import MAX_BATCH, MAX_BODY_BYTES, app_from_env, create_app, read_token
from ._simpool import SimulateLimits

__all__ = ["MAX_BATCH", "MAX_BODY_BYTES", "SimulateLimits", "app_from_env", "create_app",
           "read_token"]
