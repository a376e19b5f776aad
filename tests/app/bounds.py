"""How long the app tests wait for background work before they call it a failure.

The bounds are generous on purpose: a wait returns as soon as its condition holds, so a long
bound costs nothing on a quiet machine and keeps a busy one (2 cores shared with other work)
from failing a correct test. Speed is measured by ``sdsrm-app-bench``, never asserted here.
"""

JOB_S = 120.0
"""Bound on a background job (training, a prediction) or a mode change it causes."""
