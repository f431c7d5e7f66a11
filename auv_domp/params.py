"""The parameters of auv_domp, as they were imported before the schema had a package of its
own: a re-export of :mod:`auv_domp.config`, kept so that users' scripts and older notes keep
working. New code imports from :mod:`auv_domp.config`."""

from auv_domp.config import *  # noqa: F401,F403
from auv_domp.config import __all__  # noqa: F401
