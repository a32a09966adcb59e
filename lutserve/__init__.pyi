"""The names of ``lutserve``, for type checkers, and the list its ``__init__``
hands to lazy_loader: each is imported from its module on first use."""

from ._errors import TableError as TableError
from .policy._policy import REASON_CODES as REASON_CODES
from .policy._policy import SOURCE_CODES as SOURCE_CODES
from .policy._policy import LiveMode as LiveMode
from .policy._policy import Policy as Policy
from .policy._policy import PolicyPlan as PolicyPlan
from .policy._policy import PolicyPlan3D as PolicyPlan3D
from .policy._policy import PolicyPlans as PolicyPlans
from .policy._policy import PolicyPlans3D as PolicyPlans3D
from .policy._policy import precompile as precompile
from .policy._table import Table as Table
from .server import create_app as create_app
