"""Viser components of the teaching app (thin: the logic lives in :mod:`app.session`)."""

from app.ui.app_ui import AppUI
from app.ui.scene import SceneView, ellipsoid_transforms
from app.ui.teaching_view import TeachingView

__all__ = ["AppUI", "SceneView", "TeachingView", "ellipsoid_transforms"]
