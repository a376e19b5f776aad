"""The Viser layer: GUI panel, handles and scene, wired to a :class:`app.teaching.session.Session`.

Everything here is thin: callbacks call one session method and show the returned notice; the
simulation loop calls :meth:`AppUI.on_frame` with a snapshot. All GUI elements are created on
the server (not per client), so every browser tab shows and controls the same session.
"""

from __future__ import annotations

import functools
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

import numpy as np
import viser
import viser.uplot
from scipy.spatial.transform import Rotation

from app.teaching import config
from app.teaching.config import InputError
from app.teaching.playback import predict_path
from app.teaching.session import DEMONSTRATED_GOAL, Frame, Notice, Session, SessionView, StartChoice
from app.teaching.tangent_space import EXPLANATION, teaching_data
from app.teaching.text import md
from app.teaching.training import format_report
from app.teaching.ui.framing import View, camera_basis, frame_points
from app.teaching.ui.plots import PlotsPanel
from app.teaching.ui.scene import ELLIPSOID_RADIUS, GOAL_COLOR, PALETTE, UP, SceneView
from app.teaching.ui.teaching_view import ORIGIN, TeachingView
from app.teaching.ui.texts import SHORTCUTS, STIFFNESS_LEGEND, shortcuts_markdown, status_box

#: Length (m) of the goal gizmo's arrows: large, so it is grabbed at the first try on a projector.
GOAL_GIZMO_SCALE = 0.22
#: How many stiffness ellipsoids are drawn along the predicted path.
ELLIPSOIDS_ALONG_PATH = 10

_LEVEL_COLOR = {"info": "blue", "success": "green", "warning": "yellow", "error": "red"}
_PUSH_DIRS = {
    "+x (forward)": (1.0, 0.0, 0.0),
    "-x (back)": (-1.0, 0.0, 0.0),
    "+y (left)": (0.0, 1.0, 0.0),
    "-y (right)": (0.0, -1.0, 0.0),
    "+z (up)": (0.0, 0.0, 1.0),
    "-z (down)": (0.0, 0.0, -1.0),
}

#: What the Drag buttons choose: the handle that is shown (never both at once, so never on top
#: of each other).
_DRAG_TARGETS = ("Goal", "Hand")


def depth_step(delta: np.ndarray, camera_position: np.ndarray, camera_look_at: np.ndarray) -> np.ndarray:
    """A Shift-drag of a ball: its move (3,) in the plane facing the camera, turned into depth.

    The screen-up part of ``delta`` (m) becomes a move as long away from the camera (drag up:
    further away, drag down: nearer); the rest of the drag is dropped, so the handle keeps its
    place on the screen while it goes in depth.
    """
    forward, _, screen_up = camera_basis(camera_position, camera_look_at, UP)
    return float(np.dot(delta, screen_up)) * forward


def rpy_deg_to_quat(rpy: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (deg; extrinsic x, then y, then z) to a unit quaternion ``(w, x, y, z)``."""
    x, y, z, w = Rotation.from_euler("xyz", np.asarray(rpy, float), degrees=True).as_quat()
    return np.array([w, x, y, z])


def quat_to_rpy_deg(q: np.ndarray) -> np.ndarray:
    """A unit quaternion ``(w, x, y, z)`` as roll, pitch, yaw (deg), the inverse of :func:`rpy_deg_to_quat`."""
    w, x, y, z = np.asarray(q, float)
    return Rotation.from_quat([x, y, z, w]).as_euler("xyz", degrees=True)


def start_label(choice: StartChoice, demos: tuple[Any, ...] | list[Any]) -> str:
    """What the Start dropdown shows for ``choice``, a demo's start named after the demo."""
    if choice.kind == "hand":
        return "current pose"
    if choice.kind == "first demo":
        return "first demo"
    name = next((d.name for d in demos if d.uid == choice.demo_uid), choice.demo_uid)
    return f"start of {name}"


class AppUI:
    """GUI and scene of the teaching app.

    Parameters
    ----------
    server : viser.ViserServer
    session : Session
    urdf : yourdfpy.URDF
        Visual Panda.
    objects : list of SceneObject
        The stacking scene.
    """

    def __init__(self, server: viser.ViserServer, session: Session, urdf: Any, objects: list[Any]) -> None:
        self.server = server
        self.session = session
        self.scene = SceneView(server, urdf, objects)
        self.teaching = TeachingView(server)
        self._lock = threading.Lock()  # serialises slow refreshes
        self._seen_revision = -1
        self._seen_handle_version = -1
        self._last_slow = 0.0
        self._last_plot = 0.0
        self._dragging_handle = False
        self._dragging_goal = False
        #: a Shift-drag's start, per handle: where the handle and the pointer were
        self._depth_drag_start: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._prediction: dict[str, Any] | None = None
        self._prediction_key: Any = None
        self._prediction_busy = False
        self._teaching_key: Any = None
        self._frames_drawn = 0
        self._last_trace: dict[str, np.ndarray] | None = None
        self._uid_of_label: dict[str, str] = {}
        self._skill_uid_of_label: dict[str, str] = {}
        self._view = session.view()
        self._start_of_label: dict[str, StartChoice] = {}
        self._drag_target = "Goal" if self._view.skill is not None else "Hand"
        self._goal_fields_key: Any = None
        self._shown_mode = ""
        self._build_gui()
        self._build_handles()
        session.add_frame_listener(self.on_frame)
        server.on_client_connect(self._frame_when_sized)

    # ===================================================================================== GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        gui.add_markdown("**SDS-RM teaching app**: drag the hand to **Record** demos, **Train**, then **Play**.")
        # A fixed-height box: a message that wraps never moves the buttons below it.
        self.status_md = gui.add_html(status_box("starting", "idle", ""))
        tabs = gui.add_tab_group()
        with tabs.add_tab("Play", viser.Icon.PLAYER_PLAY):
            self._build_play_tab()
        with tabs.add_tab("Teach", viser.Icon.HAND_GRAB):
            self._build_teach_tab()
        with tabs.add_tab("Train", viser.Icon.BRAIN):
            self._build_train_tab()
        with tabs.add_tab("Plots", viser.Icon.CHART_LINE):
            self.plots = PlotsPanel(gui)
        with tabs.add_tab("Learn", viser.Icon.SCHOOL):
            self._build_learn_tab()
        with gui.add_folder("Messages", expand_by_default=False):
            self.log_md = gui.add_markdown("")
        with gui.add_folder("Keys and view", expand_by_default=False):
            gui.add_markdown(shortcuts_markdown())
            self.btn_reset_view = gui.add_button(
                "Reset view",
                icon=viser.Icon.FOCUS_CENTERED,
                hint="The initial view, with the robot beside the panel (V)",
            )
        self._commands = {label: gui.add_command(label, description=text, hotkey=key) for key, label, text in SHORTCUTS}

        self._wire_gui()

    def _build_play_tab(self) -> None:
        gui, v = self.server.gui, self._view
        self._start_of_label = self._start_labels(v)
        self.btn_play = gui.add_button(
            "Play",
            icon=viser.Icon.PLAYER_PLAY,
            color="blue",
            hint="Run the trained skill from the start below (space)",
        )
        self.btn_pause = gui.add_button(
            "Pause", icon=viser.Icon.PLAYER_PAUSE, hint="Hold the robot where it is; press again to resume (space)"
        )
        self.btn_stop = gui.add_button("Stop", icon=viser.Icon.PLAYER_STOP, hint="End the playback")
        self.start_dd = gui.add_dropdown(
            "Start from", options=list(self._start_of_label), initial_value=start_label(v.start_choice, v.demos)
        )
        self.speed_dd = gui.add_dropdown(
            "Speed",
            options=list(config.PLAYBACK_SPEEDS),
            initial_value=v.speed_choice,
            hint="How fast the robot moves along the learned path, also while it plays",
        )
        self.drag_buttons = gui.add_button_group("Drag", options=_DRAG_TARGETS)
        self.drag_md = gui.add_markdown("")
        with gui.add_folder("Goal"):
            self.goal_dd = gui.add_dropdown(
                "Goal preset", options=list(v.goal_presets), initial_value=DEMONSTRATED_GOAL
            )
            low, high = config.WORKSPACE_LOW, config.WORKSPACE_HIGH
            self.goal_pos = gui.add_vector3(
                "Goal position (m)",
                initial_value=(0.0, 0.0, 0.0),
                step=0.005,
                min=tuple(low),
                max=tuple(high),
                hint="x forward, y left, z up, from the robot's base",
            )
            r = config.GOAL_ANGLE
            self.goal_rpy = gui.add_vector3(
                "Goal roll, pitch, yaw (deg)",
                initial_value=(0.0, 0.0, 0.0),
                step=r.step,
                min=(r.low,) * 3,
                max=(r.high,) * 3,
                hint="Turns about the base's x, y and z axes, in that order",
            )
            self.btn_reset_goal = gui.add_button("Reset goal", hint="Back to the demonstrated goal")
        with gui.add_folder("Push", expand_by_default=False):
            self.push_dir = gui.add_dropdown("Push direction", options=list(_PUSH_DIRS), initial_value="+y (left)")
            r = config.PUSH_FORCE
            self.push_n = gui.add_slider("Push force (N)", min=r.low, max=r.high, step=r.step, initial_value=r.default)
            self.btn_push = gui.add_button("Push", icon=viser.Icon.HAND_FINGER, hint="Push the hand (P)")
        with gui.add_folder("Stiffness", expand_by_default=False):
            self.cb_ellipsoids = gui.add_checkbox("Stiffness ellipsoids", initial_value=True)
            self.legend_md = gui.add_markdown("")

    def _build_teach_tab(self) -> None:
        gui = self.server.gui
        self.btn_record = gui.add_button(
            "Record",
            icon=viser.Icon.PLAYER_RECORD,
            color="red",
            hint="Start recording, then drag the handle at the hand (R)",
        )
        self.btn_stop_recording = gui.add_button(
            "Stop recording", icon=viser.Icon.PLAYER_STOP, hint="End the recording and save it (R)"
        )
        self.btn_new_skill = gui.add_button(
            "New skill", icon=viser.Icon.PLUS, hint="Put the current demos aside (hidden) to teach another motion"
        )
        self.demos_md = gui.add_markdown("")
        self.demo_dd = gui.add_dropdown("Demo", options=["(none)"], initial_value="(none)")
        self.demo_name = gui.add_text("Demo name", initial_value="")
        self.btn_rename = gui.add_button("Rename")
        self.btn_hide = gui.add_button("Hide / show")
        self.btn_delete = gui.add_button(
            "Delete", color="red", hint="Its file goes to trash/; Undo delete brings it back"
        )
        self.btn_undo = gui.add_button("Undo delete", icon=viser.Icon.ARROW_BACK_UP, visible=False)
        self.btn_save_again = gui.add_button(
            "Save again",
            icon=viser.Icon.DEVICE_FLOPPY,
            visible=False,
            hint="Write the demos that could not be saved",
        )
        self.upload = gui.add_upload_button(
            "Import demos",
            icon=viser.Icon.UPLOAD,
            mime_type="*/*",
            hint="A demo (.json or .npz) or a bundle exported here",
        )
        self.btn_export = gui.add_button("Export demos", icon=viser.Icon.DOWNLOAD)

    def _build_train_tab(self) -> None:
        gui, v = self.server.gui, self._view
        r = config.GAUSSIANS
        self.sl_k = gui.add_slider(
            "Gaussians", min=r.low, max=r.high, step=r.step, initial_value=v.train_params["n_components"]
        )
        r = config.GAIN
        self.num_gain = gui.add_number(
            "Gain k (1/s, 0 = auto)", initial_value=r.default, min=r.low, max=r.high, step=r.step
        )
        r = config.GOAL_STIFFNESS
        self.sl_kp = gui.add_slider(
            "Goal stiffness (N/m)", min=r.low, max=r.high, step=r.step, initial_value=v.train_params["k_p_goal"]
        )
        self.cb_autoplay = gui.add_checkbox("Play after training", initial_value=v.auto_play)
        self.btn_train = gui.add_button(
            "Train", icon=viser.Icon.BRAIN, color="green", hint="Learn a skill from the visible demos"
        )
        self.progress = gui.add_progress_bar(0.0, visible=False)
        self.report_md = gui.add_markdown("*No skill trained yet.*")
        with gui.add_folder("Saved skills", expand_by_default=False):
            self.skill_dd = gui.add_dropdown("Skill", options=["(none)"], initial_value="(none)")
            self.skill_name = gui.add_text("Skill name", initial_value="", hint="The name for Save as and Rename")
            self.skill_buttons = gui.add_button_group("Action", options=self._SKILL_ACTIONS)

    def _build_learn_tab(self) -> None:
        gui = self.server.gui
        self.cb_teach = gui.add_checkbox("Show tangent space", initial_value=True)
        self.teach_dd = gui.add_dropdown("Space", options=["position", "orientation"], initial_value="position")
        self.teach_md = gui.add_markdown("*Train a skill to see what SDS-RM learned.*")

    def _tell(self, event: Any, notice: Notice | None) -> None:
        """Show a notice: the status line for everyone, a toast for the tab that acted if bad."""
        if notice is None:
            return
        client = getattr(event, "client", None)
        if client is not None and notice.level in ("warning", "error"):
            try:
                client.add_notification(
                    notice.level.capitalize(), notice.text, auto_close_seconds=8.0, color=_LEVEL_COLOR[notice.level]
                )
            except Exception:  # noqa: BLE001 - a closed tab
                pass

    def _selected_uid(self) -> str | None:
        """The demo whose label the dropdown shows (labels are unique, see :meth:`_labels`)."""
        return self._uid_of_label.get(self.demo_dd.value)

    @staticmethod
    def _unique_labels(items: list[tuple[str, str]]) -> dict[str, str]:
        """``(label, uid)`` pairs as a dict label -> uid, a repeated label made unique by its uid."""
        labels: dict[str, str] = {}
        for label, uid in items:
            if label in labels:
                label = f"{label} [{uid}]"
            labels[label] = uid
        return labels

    def _labels(self, demos: tuple[Any, ...], unsaved: frozenset[str]) -> dict[str, str]:
        """A unique dropdown label for each demo, label -> uid."""
        return self._unique_labels(
            [
                (
                    d.name + (" (not saved)" if d.uid in unsaved else "") + (" (hidden)" if d.hidden else ""),
                    d.uid,
                )
                for d in demos
            ]
        )

    @staticmethod
    def _start_labels(view: SessionView) -> dict[str, StartChoice]:
        """A dropdown label for each start a playback may have, label -> start."""
        return {start_label(choice, view.demos): choice for choice in view.start_options}

    def _chosen_start(self) -> StartChoice | None:
        """The start whose label the Start dropdown shows, or None for a label not offered."""
        return self._start_of_label.get(self.start_dd.value)

    def _skill_labels(self, records: list[Any], active_uid: str | None) -> dict[str, str]:
        """A unique dropdown label for each saved skill, label -> uid."""
        return self._unique_labels([(r.name + (" (in use)" if r.uid == active_uid else ""), r.uid) for r in records])

    #: The buttons of the Saved skills folder.
    _SKILL_ACTIONS = ("Load", "Save as", "Rename", "Delete")

    def skill_action(self, action: str, event: Any = None) -> Notice:
        """What a button of the Saved skills folder does, on the chosen skill and the Name field."""
        s = self.session
        uid = self._skill_uid_of_label.get(self.skill_dd.value)
        name = self.skill_name.value
        if action == "Save as":
            notice = s.save_skill(name if name.strip() else None)
        elif uid is None:
            notice = s.notify("warning", f"Choose a saved skill to {action.lower()}")
        elif action == "Load":
            notice = s.load_skill(uid)
            if notice.ok:
                self._show_train_params()
        elif action == "Rename":
            notice = s.rename_skill(uid, name)
        elif action == "Delete":
            notice = s.delete_skill(uid)
        else:
            raise InputError(f"Unknown skill action {action!r}; choose one of {', '.join(self._SKILL_ACTIONS)}")
        self._tell(event, notice)
        return notice

    def _show_train_params(self) -> None:
        """Put the training parameters of the session (those of a loaded skill) on the sliders."""
        params = self.session.view().train_params
        self.sl_k.value = params["n_components"]
        self.sl_kp.value = params["k_p_goal"]
        self.num_gain.value = 0.0 if params["gain"] is None else params["gain"]

    def _run_safely(self, event: Any, action: Callable[[], Notice | None]) -> None:
        """Run a callback's ``action`` and show its notice; never raise into viser.

        A bad value is shown as a warning; anything else as an error, with the traceback on the
        server's console.
        """
        try:
            self._tell(event, action())
        except InputError as exc:
            self._tell(event, self.session.notify("warning", str(exc)))
        except Exception as exc:  # noqa: BLE001 - a GUI callback must never raise into viser
            traceback.print_exc()
            self._tell(event, self.session.notify("error", f"Something went wrong: {type(exc).__name__}: {exc}"))

    def _guarded(self, register: Callable[[Callable[[Any], None]], Any]) -> Callable[[Callable[[Any], None]], Any]:
        """``@self._guarded(button.on_click)``: register a callback that never raises into viser."""

        def decorate(fn: Callable[[Any], None]) -> Any:
            @functools.wraps(fn)
            def safe(event: Any) -> None:
                self._run_safely(event, lambda: fn(event))

            return register(safe)

        return decorate

    def _wire_gui(self) -> None:
        self._wire_play()
        self._wire_teach()
        self._wire_train()
        self._wire_views()

    def _wire_play(self) -> None:
        """The Play tab: playback, start, speed, the dragged handle, the goal, the push."""
        s = self.session
        g = self._guarded

        @g(self.btn_stop.on_click)
        def _(event: Any) -> None:
            self._tell(event, s.stop())

        @g(self.speed_dd.on_update)
        def _(event: Any) -> None:
            if event.client is not None:
                self._tell(event, s.set_speed(str(self.speed_dd.value)))

        @g(self.btn_pause.on_click)
        def _(event: Any) -> None:
            self._tell(event, s.resume() if s.view().paused else s.pause())

        @g(self.drag_buttons.on_click)
        def _(event: Any) -> None:
            self._tell(event, self.set_drag_target(str(self.drag_buttons.value)))

        @g(self.goal_dd.on_update)
        def _(event: Any) -> None:
            if event.client is None:  # set by the server itself
                return
            self._tell(event, s.use_goal_preset(str(self.goal_dd.value)))
            self._move_goal_handle()

        @g(self.goal_pos.on_update)
        def _(event: Any) -> None:
            if event.client is not None:
                self._tell(event, self.goal_from_fields())

        @g(self.goal_rpy.on_update)
        def _(event: Any) -> None:
            if event.client is not None:
                self._tell(event, self.goal_from_fields())

        @g(self.btn_play.on_click)
        def _(event: Any) -> None:
            start = self._chosen_start()
            if start is None:
                refused = f"Cannot start from {self.start_dd.value!r}: choose one of the listed starts"
                self._tell(event, s.notify("warning", refused))
                return
            s.choose_start(start)
            self._tell(event, s.play(start))

        @g(self.start_dd.on_update)
        def _(event: Any) -> None:
            start = self._chosen_start()
            if start is not None:
                s.choose_start(start)
            self._prediction_key = None

        @g(self.btn_reset_goal.on_click)
        def _(event: Any) -> None:
            self._tell(event, s.reset_goal())
            self._move_goal_handle()

        @g(self.btn_push.on_click)
        def _(event: Any) -> None:
            self._tell(event, self.push())

    def _wire_teach(self) -> None:
        """The Teach tab: recording, new skill and the demo list."""
        s = self.session
        g = self._guarded

        @g(self.btn_record.on_click)
        def _(event: Any) -> None:
            self._tell(event, self._record())

        @g(self.btn_stop_recording.on_click)
        def _(event: Any) -> None:
            self._tell(event, s.stop())

        @g(self.btn_new_skill.on_click)
        def _(event: Any) -> None:
            notice = s.new_skill()
            if notice.ok:
                self.set_drag_target("Hand")
            self._tell(event, notice)

        @g(self.btn_undo.on_click)
        def _(event: Any) -> None:
            self._tell(event, s.undo_delete())

        @g(self.demo_dd.on_update)
        def _(event: Any) -> None:
            uid = self._selected_uid()
            d = s.demo(uid) if uid else None
            self.demo_name.value = d.name if d else ""

        @g(self.btn_rename.on_click)
        def _(event: Any) -> None:
            uid = self._selected_uid()
            if uid is None:
                self._tell(event, s.notify("warning", "Choose a demo to rename"))
                return
            self._tell(event, s.rename_demo(uid, self.demo_name.value))

        @g(self.btn_hide.on_click)
        def _(event: Any) -> None:
            uid = self._selected_uid()
            d = s.demo(uid) if uid else None
            if d is None:
                self._tell(event, s.notify("warning", "Choose a demo to hide or show"))
                return
            self._tell(event, s.set_hidden(uid, not d.hidden))

        @g(self.btn_save_again.on_click)
        def _(event: Any) -> None:
            self._tell(event, s.save_unsaved())

        @g(self.btn_delete.on_click)
        def _(event: Any) -> None:
            uid = self._selected_uid()
            if uid is None:
                self._tell(event, s.notify("warning", "Choose a demo to delete"))
                return
            self._tell(event, s.delete_demo(uid))

        @g(self.upload.on_upload)
        def _(event: Any) -> None:
            f = self.upload.value
            self._tell(event, s.import_bytes(str(f.name or "upload"), f.content))

        @g(self.btn_export.on_click)
        def _(event: Any) -> None:
            if event.client is None:
                return
            event.client.send_file_download("sdsrm_demos.json", s.export_bytes())

    def _wire_train(self) -> None:
        """The Train tab: training and the saved skills."""
        s = self.session
        g = self._guarded

        @g(self.btn_train.on_click)
        def _(event: Any) -> None:
            s.set_train_params(n_components=self.sl_k.value, gain=self.num_gain.value, k_p_goal=self.sl_kp.value)
            s.set_auto_play(self.cb_autoplay.value is True)
            start = self._chosen_start()
            if start is not None:
                s.choose_start(start)
            self._tell(event, s.train())

        @g(self.skill_dd.on_update)
        def _(event: Any) -> None:
            record = s.skill_by_uid(self._skill_uid_of_label.get(self.skill_dd.value, ""))
            self.skill_name.value = record.name if record else ""

        @g(self.skill_buttons.on_click)
        def _(event: Any) -> None:
            self.skill_action(str(self.skill_buttons.value), event)

    def _wire_views(self) -> None:
        """The views: the tangent space, the ellipsoids, the camera and the keys."""
        g = self._guarded

        @g(self.btn_reset_view.on_click)
        def _(event: Any) -> None:
            self.reset_view()

        @g(self.cb_teach.on_update)
        def _(event: Any) -> None:
            self.teaching.set_visible(bool(self.cb_teach.value))

        @g(self.teach_dd.on_update)
        def _(event: Any) -> None:
            self._teaching_key = None

        @g(self.cb_ellipsoids.on_update)
        def _(event: Any) -> None:
            self._prediction_key = None

        for key, label, _text in SHORTCUTS:
            self._commands[label].on_trigger(self._guarded_command(self.shortcut_action(key)))

    def _guarded_command(self, action: Callable[[], Notice | None]) -> Callable[[Any], None]:
        """A command palette callback that runs ``action`` and shows its notice, never raising."""
        return lambda event: self._run_safely(event, action)

    def shortcut_action(self, key: str) -> Callable[[], Notice | None]:
        """What the shortcut ``key`` of :data:`SHORTCUTS` does."""
        s = self.session
        actions: dict[str, Callable[[], Notice | None]] = {
            "space": lambda: s.toggle_play(),
            "R": lambda: s.stop() if s.view().mode == "recording" else self._record(),
            "P": self.push,
            "G": lambda: self.set_drag_target("Hand" if self.drag_target == "Goal" else "Goal"),
            "V": self.reset_view,
        }
        if key not in actions:
            raise InputError(f"Unknown shortcut {key!r}; the keys are {', '.join(k for k, _, _ in SHORTCUTS)}")
        return actions[key]

    def _record(self) -> Notice:
        notice = self.session.start_recording()
        if notice.ok:
            self.set_drag_target("Hand")
        return notice

    def push(self) -> Notice:
        """Push the hand with the direction and force the Push folder shows."""
        direction = _PUSH_DIRS.get(self.push_dir.value)
        if direction is None:
            raise InputError(f"Unknown push direction {self.push_dir.value!r}; choose one of the list")
        f = np.array(direction) * config.PUSH_FORCE.check(self.push_n.value, "The push force")
        return self.session.push(f)

    def reset_view(self) -> None:
        """Every tab's camera back to the initial view, framed for its window (:meth:`framed_view`)."""
        for client in self.server.get_clients().values():
            self._frame(client)

    def points_to_frame(self) -> np.ndarray:
        """What a view must show, shape (N, 3): the robot's base and hand, the goal, where the
        visible demos start and end (the rack is where they end), and the teaching view's origin."""
        v = self.session.view()
        hand_p, _ = self.session.hand_pose()
        points = [np.zeros(3), hand_p, ORIGIN]
        points += [d.p[i] for d in v.demos if not d.hidden for i in (0, -1)]
        if v.goal is not None:
            points.append(v.goal[0])
        return np.array(points, dtype=float)

    def framed_view(self, width_px: float, height_px: float, fov: float) -> View:
        """The initial view's direction, placed so :meth:`points_to_frame` are left of the panel
        in a window of ``width_px`` x ``height_px`` (see :func:`app.teaching.ui.framing.frame_points`)."""
        initial = self.server.initial_camera
        start = View(np.asarray(initial.position, float), np.asarray(initial.look_at, float))
        return frame_points(self.points_to_frame(), start, UP, fov=fov, width_px=width_px, height_px=height_px)

    def _frame(self, client: Any) -> None:
        camera = client.camera
        if camera.update_timestamp == 0.0:  # the tab has not told its window's size yet
            return
        try:
            view = self.framed_view(camera.image_width, camera.image_height, camera.fov)
        except ValueError:  # a window size no browser has (a forged camera message): keep the view
            return
        with client.atomic():
            camera.up_direction = UP
            camera.position = view.position
            camera.look_at = view.look_at

    def _frame_when_sized(self, client: Any) -> None:
        """Frame a new tab's view as soon as it tells the size of its window.

        The tab sends its camera before and after it applies the initial view, so each message
        that reports the initial view is answered with the framed one (a few times at most: the
        user's own moves never report it again).
        """
        initial = self.server.initial_camera
        tries = [0]

        @client.camera.on_update
        def _(camera: Any) -> None:
            at_initial = np.allclose(camera.position, initial.position, atol=1e-4) and np.allclose(
                camera.look_at, initial.look_at, atol=1e-4
            )
            if at_initial and tries[0] < 5:
                tries[0] += 1
                self._frame(client)

    # ------------------------------------------------------------------------------ the goal
    @property
    def drag_target(self) -> str:
        """The handle the user drags: "Goal" or "Hand" (see :meth:`handles_shown`)."""
        return self._drag_target

    def set_drag_target(self, target: str) -> Notice | None:
        """Choose the handle to drag; the other one is hidden."""
        if target not in _DRAG_TARGETS:
            raise InputError(f"Unknown drag target {target!r}; choose one of {', '.join(_DRAG_TARGETS)}")
        self._drag_target = target
        self._show_handles()
        if target == "Goal" and self.session.view().skill is None:
            return self.session.notify("info", "Train a skill first: the goal is where a skill ends")
        return None

    def handles_shown(self) -> tuple[bool, bool]:
        """Whether the hand handle and the goal handle are shown now (never both).

        Recording drags the hand; a playback moves the hand itself, so only the goal can be
        dragged; otherwise the Drag choice decides (the goal exists only once a skill is trained).
        """
        v = self.session.view()
        mode = v.mode
        if mode == "recording":
            return True, False
        has_goal = v.skill is not None and v.goal is not None
        if mode == "playing":
            return False, has_goal
        if mode == "training":
            return False, False
        goal = self._drag_target == "Goal" and has_goal
        return not goal, goal

    def _show_handles(self) -> None:
        hand, goal = self.handles_shown()
        self.hand_handle.visible = hand
        self.goal_handle.visible = goal
        what = "the goal (yellow ball)" if goal else "the hand" if hand else "nothing (the robot is busy)"
        self.drag_md.content = (
            f"You drag **{what}**: its ball moves freely (Shift + drag up or down: in depth), "
            "its arrows along one axis, its rings turn it."
        )

    def goal_from_fields(self) -> Notice | None:
        """Set the goal from the position and roll-pitch-yaw fields."""
        p = config.check_point(self.goal_pos.value, "The goal position")
        rpy = [
            config.GOAL_ANGLE.check(v, f"The goal {axis} angle")
            for v, axis in zip(self.goal_rpy.value, ("roll", "pitch", "yaw"))
        ]
        if self.session.view().skill is None:
            return self.session.notify("info", "Train a skill first: the goal is where a skill ends")
        notice = self.session.set_goal(p, rpy_deg_to_quat(np.array(rpy)))
        self._move_goal_handle()
        return notice

    def _show_goal_in_fields(self, goal: tuple[np.ndarray, np.ndarray] | None) -> None:
        """The goal fields follow the goal (dragged, preset or reset), rounded as the fields show."""
        if goal is None:
            return
        goal_p, goal_q = goal
        key = (tuple(np.round(goal_p, 4)), tuple(np.round(goal_q, 4)))
        if key == self._goal_fields_key:
            return
        self._goal_fields_key = key
        self.goal_pos.value = tuple(float(v) for v in np.round(goal_p, 3))
        self.goal_rpy.value = tuple(float(v) for v in np.round(quat_to_rpy_deg(goal_q), 1))

    # ================================================================================= handles
    def _build_handles(self) -> None:
        s = self.session
        sc = self.server.scene
        p, q = s.hand_pose()
        self.hand_handle = sc.add_transform_controls(
            "/hand_handle", scale=0.2, line_width=4.0, position=p, wxyz=q, depth_test=False, opacity=0.9
        )
        gp, gq = self._view.goal or self._default_goal()
        # Large arrows and rings: grabbed at the first try on a projector.
        self.goal_handle = sc.add_transform_controls(
            "/goal_handle",
            scale=GOAL_GIZMO_SCALE,
            line_width=5.0,
            position=gp,
            wxyz=gq,
            depth_test=False,
            opacity=1.0,
            visible=False,
        )
        # Balls at the handles' centres: dragged, they move freely in the plane facing the camera
        # (the gizmo's arrows move along one axis, its rings turn).
        self.hand_grab = sc.add_icosphere(
            "/hand_handle/grab", radius=0.03, color=(255, 60, 200), opacity=0.5, cast_shadow=False, receive_shadow=False
        )
        self.goal_grab = sc.add_icosphere(
            "/goal_handle/grab", radius=0.032, color=GOAL_COLOR, opacity=0.6, cast_shadow=False, receive_shadow=False
        )
        self._show_handles()

        g = self._guarded

        # async: viser then runs the phases of a drag in order, on its event loop.
        @self.hand_grab.on_drag
        async def _(event: Any) -> None:
            self._dragging_handle = event.phase != "end"
            self._run_safely(event, lambda: self.drag_by("Hand", np.subtract(event.end_position, event.start_position)))

        @self.goal_grab.on_drag
        async def _(event: Any) -> None:
            self._dragging_goal = event.phase != "end"
            self._run_safely(event, lambda: self.drag_by("Goal", np.subtract(event.end_position, event.start_position)))

        # With Shift held, a ball goes in depth (towards or away from the camera) instead.
        @self.hand_grab.on_drag("left", modifier="shift")
        async def _(event: Any) -> None:
            self._dragging_handle = event.phase != "end"
            self._run_safely(event, lambda: self._depth_drag("Hand", event))

        @self.goal_grab.on_drag("left", modifier="shift")
        async def _(event: Any) -> None:
            self._dragging_goal = event.phase != "end"
            self._run_safely(event, lambda: self._depth_drag("Goal", event))

        @g(self.hand_handle.on_update)
        def _(event: Any) -> None:
            self._dragging_handle = event.phase != "end"
            self._tell(event, s.set_handle(self.hand_handle.position, self.hand_handle.wxyz))

        @g(self.goal_handle.on_update)
        def _(event: Any) -> None:
            self._dragging_goal = event.phase != "end"
            self._tell(event, s.set_goal(self.goal_handle.position, self.goal_handle.wxyz))

    def _depth_drag(self, target: str, event: Any) -> Notice | None:
        """A Shift-drag of a ball: the handle goes in depth by as much as the pointer went up
        since the drag began (measured from where it began, so holding still holds the handle)."""
        handle = self.hand_handle if target == "Hand" else self.goal_handle
        camera = event.client.camera
        if camera.update_timestamp == 0.0:  # no camera known yet for that tab: no depth either
            return None
        if event.phase == "start" or target not in self._depth_drag_start:
            self._depth_drag_start[target] = (np.array(handle.position, float), np.array(event.end_position, float))
        handle_start, pointer_start = self._depth_drag_start[target]
        step = depth_step(
            np.subtract(event.end_position, pointer_start),
            np.asarray(camera.position, float),
            np.asarray(camera.look_at, float),
        )
        if event.phase == "end":
            self._depth_drag_start.pop(target, None)
        return self.drag_by(target, handle_start + step - np.asarray(handle.position, float))

    def drag_by(self, target: str, delta: np.ndarray) -> Notice | None:
        """Move the hand or the goal handle by ``delta`` (m), as a free drag of its ball does.

        Refused (with a message) when that handle is not the one shown: the other one is hidden
        so that nobody drags the robot while it plays.
        """
        hand, goal = self.handles_shown()
        if target not in _DRAG_TARGETS:
            raise InputError(f"Unknown drag target {target!r}; choose one of {', '.join(_DRAG_TARGETS)}")
        if (target == "Hand" and not hand) or (target == "Goal" and not goal):
            return self.session.notify("info", f"The {target.lower()} cannot be dragged now")
        handle = self.hand_handle if target == "Hand" else self.goal_handle
        step = np.asarray(delta, float).reshape(-1)
        if step.shape != (3,) or not np.all(np.isfinite(step)):
            raise InputError(f"A drag must be three finite numbers (m), got {np.asarray(delta).tolist()}")
        new_p = np.asarray(handle.position, float) + step
        if target == "Hand":
            notice = self.session.set_handle(new_p, np.asarray(handle.wxyz, float))
        else:
            notice = self.session.set_goal(new_p, np.asarray(handle.wxyz, float))
        if notice is None or notice.ok:
            handle.position = new_p
        return notice

    def _default_goal(self) -> tuple[np.ndarray, np.ndarray]:
        demos = self.session.visible_demos()
        if demos:
            return demos[0].p[-1], demos[0].q[-1]
        return self.session.hand_pose()

    def _move_goal_handle(self, goal: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Put the goal handle at ``goal`` (default: the session's goal now), if there is one."""
        goal = goal or self.session.view().goal
        if goal is not None:
            self.goal_handle.position, self.goal_handle.wxyz = goal

    # =========================================================================== per frame
    def on_frame(self, fr: Frame) -> None:
        """Called by the simulation loop (its thread) after each frame's physics."""
        with self.server.atomic():
            self.scene.update_robot(fr.link_poses, fr.ee_p, fr.ee_q)
            self.scene.update_hand_ellipsoid(
                fr.ee_p, fr.K_p if self.cb_ellipsoids.value else None, self._view.train_params["k_p_goal"]
            )
            self.scene.update_push(fr.ee_p, fr.push_force)
            if fr.mode != self._shown_mode:
                # Play drags the goal; Record drags the hand.
                if fr.mode == "playing":
                    self._drag_target = "Goal"
                elif fr.mode == "recording":
                    self._drag_target = "Hand"
                self._shown_mode = fr.mode
                self._show_handles()
            if fr.mode in ("playing", "training"):
                if not self._dragging_handle:
                    self.hand_handle.position = fr.ee_p
                    self.hand_handle.wxyz = fr.ee_q
            elif fr.handle_version != self._seen_handle_version and fr.handle_p is not None:
                self._seen_handle_version = fr.handle_version
                self.hand_handle.position = fr.handle_p
                self.hand_handle.wxyz = fr.handle_q
            if self.teaching.data is not None and fr.mode == "playing":
                x = fr.ee_p if self.teaching.data.part == "position" else fr.ee_q
                self.teaching.update_state(x)
            elif self.teaching.data is not None:
                self.teaching.update_state(None)
        self._frames_drawn += 1
        now = time.perf_counter()
        if now - self._last_slow > 0.1:
            self._last_slow = now
            fr.trace = self.session.trace_arrays()
            self._slow_refresh(fr)
            if now - self._last_plot > 0.5 and fr.trace is not None:
                self._last_plot = now
                self.plots.update(fr.trace, self.session.marks_copy())

    def _slow_refresh(self, fr: Frame) -> None:
        v = self._view = self.session.view()
        with self.server.atomic():
            # status box
            rt, fps = v.realtime_factor, v.frame_rate
            activity, progress = v.activity, v.progress
            self.progress.visible = progress is not None
            if progress is not None:
                self.progress.value = 100.0 * progress
            mode = v.mode + (" (paused)" if v.paused else "")
            extra = (f" — {activity}" if activity else "") + (
                f" · scene {fps:.0f} Hz, simulation {rt:.2f}x real time, t = {fr.sim_time:.1f} s"
            )
            self.status_md.content = status_box(v.status, mode, extra)
            pause_label = "Resume" if v.paused else "Pause"
            if self.btn_pause.label != pause_label:
                self.btn_pause.label = pause_label
                self.btn_pause.icon = viser.Icon.PLAYER_PLAY if v.paused else viser.Icon.PLAYER_PAUSE
            last = v.notices[-8:]
            marks = {"info": "ℹ️", "success": "✅", "warning": "⚠️", "error": "❌"}
            self.log_md.content = "\n\n".join(
                f"{marks[n.level]} {time.strftime('%H:%M:%S', time.localtime(n.wall_time))} {md(n.text)}"
                for n in reversed(last)
            )
            self.legend_md.content = STIFFNESS_LEGEND.format(
                radius_cm=100 * ELLIPSOID_RADIUS, k_goal=v.train_params["k_p_goal"], numbers=self._stiffness_numbers(fr)
            )
            # live paths
            self.scene.draw_path("recording", fr.recording_path, (255, 60, 60))
            tr = self._last_trace = fr.trace
            if tr is not None and len(tr["t"]) > 1:
                self.scene.draw_path("desired", tr["p_des"], (255, 255, 255), thickness=2.0)
                self.scene.draw_path("executed", tr["p_act"], (255, 60, 200), thickness=3.5)
            else:
                self.scene.draw_path("desired", None, (0, 0, 0))
                self.scene.draw_path("executed", None, (0, 0, 0))
            if v.goal is not None and not self._dragging_goal:
                gp = self.goal_handle.position
                if np.linalg.norm(np.asarray(gp) - v.goal[0]) > 1e-9:
                    self._move_goal_handle(v.goal)
                self._show_goal_in_fields(v.goal)
            self.scene.draw_goal(v.goal, v.learned_goal)
        if fr.revision != self._seen_revision:
            self._seen_revision = fr.revision
            self._refresh_lists(v)
        self._refresh_prediction(v)
        self._refresh_teaching(v)

    def _stiffness_numbers(self, fr: Frame) -> str:
        """The stiffness commanded at the hand now, in words, for the legend."""
        if fr.K_p is None:
            return "*At the hand now: no skill is commanding (press Play).*"
        lam = np.linalg.eigvalsh(0.5 * (fr.K_p + fr.K_p.T))[::-1]
        return f"At the hand now: {lam[0]:.0f} / {lam[1]:.0f} / {lam[2]:.0f} N/m (stiffest / middle / softest)."

    def _refresh_lists(self, v: SessionView | None = None) -> None:
        v = v or self.session.view()
        demos, skill, report, records, in_memory = v.demos, v.skill, v.report, v.skill_records, v.skill_record
        self._start_of_label = self._start_labels(v)
        options = list(self._start_of_label)
        self._uid_of_label = self._labels(demos, v.unsaved)
        labels = list(self._uid_of_label) or ["(none)"]
        self.btn_save_again.visible = bool(v.unsaved)
        self.btn_undo.visible = v.can_undo_delete
        self._show_handles()
        if tuple(self.demo_dd.options) != tuple(labels):
            current = self.demo_dd.value
            self.demo_dd.options = labels
            if current in labels:
                self.demo_dd.value = current
        if tuple(self.start_dd.options) != tuple(options):
            # The chosen start stays chosen when its label changes (its demo renamed).
            chosen = start_label(v.start_choice, demos) if v.start_choice in v.start_options else None
            self.start_dd.options = options
            self.start_dd.value = chosen if chosen in options else options[0]
        rows = ["| demo | samples | s | |", "|---|---|---|---|"]
        for i, d in enumerate(demos):
            r, g, b = PALETTE[i % len(PALETTE)]
            dot = f'<span style="color:rgb({r},{g},{b})">●</span>'
            state = ", ".join(x for x, on in (("not saved", d.uid in v.unsaved), ("hidden", d.hidden)) if on)
            rows.append(f"| {dot} {md(d.name)} | {d.n_samples} | {d.duration:.1f} | {state} |")
        self.demos_md.content = "\n".join(rows) if demos else "*No demos: press Record and drag the hand.*"
        colors = {d.uid: PALETTE[i % len(PALETTE)] for i, d in enumerate(demos)}
        self.scene.draw_demos([d for d in demos if not d.hidden], colors)
        if skill is None:
            self.report_md.content = "*No skill trained yet.*"
        else:
            content = "**Trained:** " + format_report(report) if report else "**Trained.**"
            if in_memory is not None:
                saved = "" if in_memory.uid else " (not saved: press Save as)"
                content += f"  \nSkill: *{md(in_memory.name)}*{saved}"
            self.report_md.content = content
        in_use_uid = in_memory.uid if in_memory is not None else None
        chosen_uid = self._skill_uid_of_label.get(self.skill_dd.value)
        self._skill_uid_of_label = self._skill_labels(records, in_use_uid)
        skill_labels = list(self._skill_uid_of_label) or ["(none)"]
        if tuple(self.skill_dd.options) != tuple(skill_labels):
            self.skill_dd.options = skill_labels
            # Keep the chosen skill chosen when its label changes (renamed, or now in use).
            chosen = [label for label, uid in self._skill_uid_of_label.items() if uid == chosen_uid]
            in_use = [label for label, uid in self._skill_uid_of_label.items() if uid == in_use_uid]
            self.skill_dd.value = (chosen or in_use or skill_labels)[0]
        if v.goal is None and not self._dragging_goal:
            gp, gq = self._default_goal()
            self.goal_handle.position, self.goal_handle.wxyz = gp, gq

    # ------------------------------------------------------------------ prediction & ellipsoids
    def _refresh_prediction(self, v: SessionView | None = None) -> None:
        """Predicted path from the chosen start to the (possibly switched) goal, with ellipsoids."""
        v = v or self.session.view()
        s = self.session
        skill, start = v.skill, v.start_pose
        key = (
            id(skill),
            None if v.goal is None else tuple(np.round(v.goal[0], 4)),
            None if v.goal is None else tuple(np.round(v.goal[1], 4)),
            v.start_choice,
            bool(self.cb_ellipsoids.value),
        )
        k_ref = v.train_params["k_p_goal"]
        if skill is None or start is None:
            self.scene.draw_path("predicted", None, (0, 0, 0))
            self.scene.draw_ellipsoids(None, None, k_ref)
            return
        if key == self._prediction_key or self._prediction_busy:
            return
        self._prediction_key = key
        self._prediction_busy = True

        def work() -> None:
            try:
                pred = predict_path(skill, start[0], start[1])
                self.scene.draw_path("predicted", pred["p"], (120, 200, 255), thickness=2.0)
                if self.cb_ellipsoids.value:
                    idx = np.linspace(0, len(pred["p"]) - 1, ELLIPSOIDS_ALONG_PATH).round().astype(int)
                    self.scene.draw_ellipsoids(pred["p"][idx], pred["K_p"][idx], k_ref)
                else:
                    self.scene.draw_ellipsoids(None, None, k_ref)
            except Exception as exc:  # noqa: BLE001 - a drawing aid only
                s.notify("warning", f"Could not predict the path: {type(exc).__name__}: {exc}")
            finally:
                self._prediction_busy = False

        threading.Thread(target=work, name="sdsrm-predict", daemon=True).start()

    # --------------------------------------------------------------------------- teaching view
    def _refresh_teaching(self, v: SessionView | None = None) -> None:
        v = v or self.session.view()
        skill, prepared = v.skill, v.skill_demos_prepared
        part = self.teach_dd.value
        key = (id(skill), part)
        if key == self._teaching_key:
            return
        self._teaching_key = key
        if skill is None or prepared is None:
            self.teaching.show_empty("Train a skill to see its tangent space here")
            return
        pos, ori, dt = prepared
        try:
            data = teaching_data(skill, part, pos, ori, dt)
        except Exception as exc:  # noqa: BLE001
            self.teach_md.content = md(f"Teaching view unavailable: {type(exc).__name__}: {exc}")
            return
        if data is None:
            self.teaching.show_empty("This skill exposes no SDS-RM model to show")
            self.teach_md.content = "*The trained skill does not expose its SDS-RM models.*"
            return
        k = int(v.train_params["n_components"])
        self.teaching.show(data, k, self._skill_demo_colors(v))
        self.teach_md.content = EXPLANATION.format(part=part, unit=data.unit, gain=data.gain, k=k)

    def _skill_demo_colors(self, v: SessionView) -> list[tuple[int, int, int]] | None:
        """The demo list's colour of each demo the skill in memory was trained on, in order."""
        record = v.skill_record
        index = {d.uid: i for i, d in enumerate(v.demos)}
        if record is None:
            return None
        return [PALETTE[index[d.uid] % len(PALETTE)] if d.uid in index else (128, 128, 128) for d in record.demos]

    # ------------------------------------------------------------------------------- plots
