"""Viser components of the teaching app (thin: the logic lives in :mod:`app.teaching.session`)."""

from app.teaching.ui.app_ui import AppUI
from app.teaching.ui.scene import SceneView, ellipsoid_transforms
from app.teaching.ui.teaching_view import TeachingView

__all__ = ["AppUI", "SceneView", "TeachingView", "ellipsoid_transforms"]
