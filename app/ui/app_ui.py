"""The Viser layer: GUI panel, handles and scene, wired to a :class:`app.session.Session`.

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

from app import config
from app.config import InputError
from app.playback import predict_path
from app.session import Frame, Notice, Session
from app.teaching import EXPLANATION, teaching_data
from app.text import md
from app.training import format_report
from app.ui.scene import PALETTE, SceneView
from app.ui.teaching_view import TeachingView

_LEVEL_COLOR = {"info": "blue", "success": "green", "warning": "yellow", "error": "red"}
_PUSH_DIRS = {
    "+x (forward)": (1.0, 0.0, 0.0), "-x (back)": (-1.0, 0.0, 0.0),
    "+y (left)": (0.0, 1.0, 0.0), "-y (right)": (0.0, -1.0, 0.0),
    "+z (up)": (0.0, 0.0, 1.0), "-z (down)": (0.0, 0.0, -1.0),
}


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
        self._prediction: dict[str, Any] | None = None
        self._prediction_key: Any = None
        self._prediction_busy = False
        self._teaching_key: Any = None
        self._frames_drawn = 0
        self._last_trace: dict[str, np.ndarray] | None = None
        self._uid_of_label: dict[str, str] = {}
        self._skill_uid_of_label: dict[str, str] = {}
        self._build_gui()
        self._build_handles()
        session.add_frame_listener(self.on_frame)

    # ===================================================================================== GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        s = self.session
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        gui.add_markdown("## SDS-RM teaching app\nTeach the Panda by dragging its hand, press **Train**, then **Play**.")
        self.status_md = gui.add_markdown("**Status:** starting")
        self.mode_md = gui.add_markdown("")

        with gui.add_folder("Skill"):
            r = config.GAUSSIANS
            self.sl_k = gui.add_slider("Gaussians", min=r.low, max=r.high, step=r.step,
                                       initial_value=s.train_params["n_components"])
            r = config.GAIN
            self.num_gain = gui.add_number("Gain k (1/s, 0 = auto)", initial_value=r.default, min=r.low, max=r.high,
                                           step=r.step)
            r = config.GOAL_STIFFNESS
            self.sl_kp = gui.add_slider("Goal stiffness (N/m)", min=r.low, max=r.high, step=r.step,
                                        initial_value=s.train_params["k_p_goal"])
            self.cb_autoplay = gui.add_checkbox("Play after training", initial_value=s.auto_play)
            self.btn_train = gui.add_button("Train", icon=viser.Icon.BRAIN, color="green")
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.report_md = gui.add_markdown("*No skill trained yet.*")
            with gui.add_folder("Saved skills", expand_by_default=False):
                self.skill_dd = gui.add_dropdown("Skill", options=["(none)"], initial_value="(none)")
                self.skill_name = gui.add_text("Skill name", initial_value="",
                                               hint="The name for Save as and Rename")
                self.skill_buttons = gui.add_button_group("Action", options=self._SKILL_ACTIONS)
            self.start_dd = gui.add_dropdown("Start from", options=s.start_options(), initial_value=s.start_choice)
            self.btn_play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, color="blue")
            self.btn_reset_goal = gui.add_button("Reset goal")
            self.push_dir = gui.add_dropdown("Push direction", options=list(_PUSH_DIRS), initial_value="+y (left)")
            r = config.PUSH_FORCE
            self.push_n = gui.add_slider("Push force (N)", min=r.low, max=r.high, step=r.step, initial_value=r.default)
            self.btn_push = gui.add_button("Push", icon=viser.Icon.HAND_FINGER)
            self.cb_ellipsoids = gui.add_checkbox("Stiffness ellipsoids", initial_value=True)

        with gui.add_folder("Teach"):
            self.btn_record = gui.add_button("Record", icon=viser.Icon.PLAYER_RECORD, color="red",
                                             hint="Start recording, then drag the handle at the hand")
            self.btn_stop = gui.add_button("Stop", icon=viser.Icon.PLAYER_STOP, hint="Stop recording or playback")
            self.demo_dd = gui.add_dropdown("Demo", options=["(none)"], initial_value="(none)")
            self.demo_name = gui.add_text("Demo name", initial_value="")
            self.btn_rename = gui.add_button("Rename")
            self.btn_hide = gui.add_button("Hide / show")
            self.btn_delete = gui.add_button("Delete", color="red")
            self.btn_save_again = gui.add_button("Save again", icon=viser.Icon.DEVICE_FLOPPY, visible=False,
                                                 hint="Write the demos that could not be saved")
            self.demos_md = gui.add_markdown("")
            self.upload = gui.add_upload_button("Import demos", icon=viser.Icon.UPLOAD, mime_type="*/*",
                                                hint="A demo (.json or .npz) or a bundle exported here")
            self.btn_export = gui.add_button("Export demos", icon=viser.Icon.DOWNLOAD)

        with gui.add_folder("Messages", expand_by_default=False):
            self.log_md = gui.add_markdown("")

        with gui.add_folder("Plots", expand_by_default=False):
            t = np.zeros(2)
            self.plot_p = gui.add_uplot(
                (t, t, t, t, t, t, t),
                ({"label": "t (s)"}, {"label": "x", "stroke": "#d62728"}, {"label": "y", "stroke": "#2ca02c"},
                 {"label": "z", "stroke": "#1f77b4"}, {"label": "x des", "stroke": "#d62728", "dash": [4, 4]},
                 {"label": "y des", "stroke": "#2ca02c", "dash": [4, 4]}, {"label": "z des", "stroke": "#1f77b4", "dash": [4, 4]}),
                title="Hand position (m)", aspect=1.6)
            self.plot_q = gui.add_uplot(
                (t, t, t, t, t),
                ({"label": "t (s)"}, {"label": "w", "stroke": "#444444"}, {"label": "x", "stroke": "#d62728"},
                 {"label": "y", "stroke": "#2ca02c"}, {"label": "z", "stroke": "#1f77b4"}),
                title="Hand orientation (quaternion)", aspect=1.6)
            self.plot_k = gui.add_uplot(
                (t, t, t, t),
                ({"label": "t (s)"}, {"label": "k1", "stroke": "#9467bd"}, {"label": "k2", "stroke": "#8c564b"},
                 {"label": "k3", "stroke": "#e377c2"}),
                title="Stiffness eigenvalues (N/m)", aspect=1.6)

        with gui.add_folder("Teaching view"):
            self.cb_teach = gui.add_checkbox("Show tangent space", initial_value=True)
            self.teach_dd = gui.add_dropdown("Space", options=["position", "orientation"], initial_value="position")
            self.teach_md = gui.add_markdown("*Train a skill to see what SDS-RM learned.*")

        self._wire_gui()

    def _tell(self, event: Any, notice: Notice | None) -> None:
        """Show a notice: the status line for everyone, a toast for the tab that acted if bad."""
        if notice is None:
            return
        client = getattr(event, "client", None)
        if client is not None and notice.level in ("warning", "error"):
            try:
                client.add_notification(notice.level.capitalize(), notice.text, auto_close_seconds=8.0,
                                        color=_LEVEL_COLOR[notice.level])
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

    def _labels(self, demos: list[Any]) -> dict[str, str]:
        """A unique dropdown label for each demo, label -> uid."""
        return self._unique_labels([
            (d.name + (" (not saved)" if d.uid in self.session.unsaved else "") + (" (hidden)" if d.hidden else ""),
             d.uid) for d in demos])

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
        params = self.session.train_params
        self.sl_k.value = params["n_components"]
        self.sl_kp.value = params["k_p_goal"]
        self.num_gain.value = 0.0 if params["gain"] is None else params["gain"]

    def _guarded(self, register: Callable[[Callable[[Any], None]], Any]) -> Callable[[Callable[[Any], None]], Any]:
        """``@self._guarded(button.on_click)``: register a callback that never raises into viser.

        A bad value is shown as a warning; anything else as an error, with the traceback on the
        server's console.
        """
        def decorate(fn: Callable[[Any], None]) -> Any:
            @functools.wraps(fn)
            def safe(event: Any) -> None:
                try:
                    fn(event)
                except InputError as exc:
                    self._tell(event, self.session.notify("warning", str(exc)))
                except Exception as exc:  # noqa: BLE001 - a GUI callback must never raise into viser
                    traceback.print_exc()
                    self._tell(event, self.session.notify("error", f"Something went wrong: {type(exc).__name__}: {exc}"))
            return register(safe)
        return decorate

    def _wire_gui(self) -> None:
        s = self.session
        g = self._guarded

        @g(self.btn_record.on_click)
        def _(event: Any) -> None:
            self._tell(event, s.start_recording())

        @g(self.btn_stop.on_click)
        def _(event: Any) -> None:
            self._tell(event, s.stop())

        @g(self.btn_train.on_click)
        def _(event: Any) -> None:
            s.set_train_params(n_components=self.sl_k.value, gain=self.num_gain.value, k_p_goal=self.sl_kp.value)
            s.auto_play = self.cb_autoplay.value is True
            s.start_choice = self.start_dd.value
            self._tell(event, s.train())

        @g(self.btn_play.on_click)
        def _(event: Any) -> None:
            s.start_choice = self.start_dd.value
            self._tell(event, s.play(self.start_dd.value))

        @g(self.start_dd.on_update)
        def _(event: Any) -> None:
            s.start_choice = self.start_dd.value
            self._prediction_key = None

        @g(self.btn_reset_goal.on_click)
        def _(event: Any) -> None:
            self._tell(event, s.reset_goal())
            self._move_goal_handle()

        @g(self.btn_push.on_click)
        def _(event: Any) -> None:
            direction = _PUSH_DIRS.get(self.push_dir.value)
            if direction is None:
                raise InputError(f"Unknown push direction {self.push_dir.value!r}; choose one of the list")
            f = np.array(direction) * config.PUSH_FORCE.check(self.push_n.value, "The push force")
            self._tell(event, s.push(f))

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

        @g(self.skill_dd.on_update)
        def _(event: Any) -> None:
            record = s.skill_by_uid(self._skill_uid_of_label.get(self.skill_dd.value, ""))
            self.skill_name.value = record.name if record else ""

        @g(self.skill_buttons.on_click)
        def _(event: Any) -> None:
            self.skill_action(str(self.skill_buttons.value), event)

        @g(self.upload.on_upload)
        def _(event: Any) -> None:
            f = self.upload.value
            self._tell(event, s.import_bytes(str(f.name or "upload"), f.content))

        @g(self.btn_export.on_click)
        def _(event: Any) -> None:
            if event.client is None:
                return
            event.client.send_file_download("sdsrm_demos.json", s.export_bytes())

        @g(self.cb_teach.on_update)
        def _(event: Any) -> None:
            self.teaching.set_visible(bool(self.cb_teach.value))

        @g(self.teach_dd.on_update)
        def _(event: Any) -> None:
            self._teaching_key = None

        @g(self.cb_ellipsoids.on_update)
        def _(event: Any) -> None:
            self._prediction_key = None

    # ================================================================================= handles
    def _build_handles(self) -> None:
        s = self.session
        sc = self.server.scene
        p, q = s.sim.ee_pose()
        self.hand_handle = sc.add_transform_controls("/hand_handle", scale=0.18, line_width=3.0,
                                                     position=p, wxyz=q, depth_test=False, opacity=0.9)
        gp, gq = (s.goal_p, s.goal_q) if s.goal_p is not None else self._default_goal()
        self.goal_handle = sc.add_transform_controls("/goal_handle", scale=0.13, line_width=2.0,
                                                     position=gp, wxyz=gq, depth_test=False, opacity=0.8)
        self.goal_label = sc.add_label("/goal_handle/label", "goal", position=(0.0, 0.0, 0.05))

        g = self._guarded

        @g(self.hand_handle.on_update)
        def _(event: Any) -> None:
            self._dragging_handle = event.phase != "end"
            self._tell(event, s.set_handle(self.hand_handle.position, self.hand_handle.wxyz))

        @g(self.goal_handle.on_update)
        def _(event: Any) -> None:
            self._dragging_goal = event.phase != "end"
            self._tell(event, s.set_goal(self.goal_handle.position, self.goal_handle.wxyz))

    def _default_goal(self) -> tuple[np.ndarray, np.ndarray]:
        demos = self.session.visible_demos()
        if demos:
            return demos[0].p[-1], demos[0].q[-1]
        p, q = self.session.sim.ee_pose()
        return p, q

    def _move_goal_handle(self) -> None:
        s = self.session
        if s.goal_p is not None:
            self.goal_handle.position = s.goal_p
            self.goal_handle.wxyz = s.goal_q

    # =========================================================================== per frame
    def on_frame(self, fr: Frame) -> None:
        """Called by the simulation loop (its thread) after each frame's physics."""
        s = self.session
        with self.server.atomic():
            self.scene.update_robot(fr.joint_config, fr.ee_p, fr.ee_q)
            self.scene.update_hand_ellipsoid(fr.ee_p, fr.K_p if self.cb_ellipsoids.value else None,
                                             s.train_params["k_p_goal"])
            self.scene.update_push(fr.ee_p, fr.push_force)
            if fr.mode in ("playing", "training"):
                if not self._dragging_handle:
                    self.hand_handle.position = fr.ee_p
                    self.hand_handle.wxyz = fr.ee_q
            elif s.handle_version != self._seen_handle_version:
                self._seen_handle_version = s.handle_version
                self.hand_handle.position = s.handle_p
                self.hand_handle.wxyz = s.handle_q
            if self.teaching.data is not None and fr.mode == "playing":
                x = fr.ee_p if self.teaching.data.part == "position" else fr.ee_q
                self.teaching.update_state(x)
            elif self.teaching.data is not None:
                self.teaching.update_state(None)
        self._frames_drawn += 1
        now = time.perf_counter()
        if now - self._last_slow > 0.1:
            self._last_slow = now
            fr.trace = s.trace_arrays()
            self._slow_refresh(fr)
            if now - self._last_plot > 0.5 and fr.trace is not None:
                self._last_plot = now
                self._update_plots(fr.trace)

    def _slow_refresh(self, fr: Frame) -> None:
        s = self.session
        with self.server.atomic():
            # status line
            rt = s.measured_realtime_factor()
            fps = s.measured_frame_rate()
            extra = ""
            if s.mode == "recording":
                extra = f" — {s.recorder.elapsed:.1f} s, {s.recorder.n_samples} samples"
            elif s.mode == "training" and s.job is not None:
                extra = f" — {md(s.job.message)}"
                self.progress.value = 100.0 * s.job.progress
            elif s.mode == "playing" and s.playback is not None:
                extra = f" — {md(s.playback.message)}"
            self.progress.visible = s.mode == "training"
            self.status_md.content = f"**Status:** {md(s.status)}"
            last = list(s.notices)[-6:]
            marks = {"info": "ℹ️", "success": "✅", "warning": "⚠️", "error": "❌"}
            self.log_md.content = "\n\n".join(
                f"{marks[n.level]} {time.strftime('%H:%M:%S', time.localtime(n.wall_time))} {md(n.text)}"
                for n in reversed(last))
            self.mode_md.content = (f"Mode: **{s.mode}**{extra}  \nScene {fps:.0f} Hz, simulation "
                                    f"{rt:.2f}x real time, t = {fr.sim_time:.1f} s")
            # live paths
            self.scene.draw_path("recording", fr.recording_path, (255, 60, 60))
            tr = self._last_trace = fr.trace
            if tr is not None and len(tr["t"]) > 1:
                self.scene.draw_path("desired", tr["p_des"], (255, 255, 255), thickness=2.0)
                self.scene.draw_path("executed", tr["p_act"], (255, 60, 200), thickness=3.5)
            else:
                self.scene.draw_path("desired", None, (0, 0, 0))
                self.scene.draw_path("executed", None, (0, 0, 0))
            if s.mode == "playing" or self._dragging_goal:
                pass
            elif s.goal_p is not None and not self._dragging_goal:
                gp = self.goal_handle.position
                if np.linalg.norm(np.asarray(gp) - s.goal_p) > 1e-9:
                    self._move_goal_handle()
            self.scene.draw_goal(None if s.goal_p is None else (s.goal_p, s.goal_q), s.learned_goal)
        if fr.revision != self._seen_revision:
            self._seen_revision = fr.revision
            self._refresh_lists()
        self._refresh_prediction()
        self._refresh_teaching()

    def _refresh_lists(self) -> None:
        s = self.session
        with s.lock:
            demos = list(s.demos)
            skill = s.skill
            report = dict(s.report)
            options = s.start_options()
            records = list(s.skill_records)
            in_memory = s.skill_record
        self._uid_of_label = self._labels(demos)
        labels = list(self._uid_of_label) or ["(none)"]
        self.btn_save_again.visible = bool(s.unsaved)
        if tuple(self.demo_dd.options) != tuple(labels):
            current = self.demo_dd.value
            self.demo_dd.options = labels
            if current in labels:
                self.demo_dd.value = current
        if tuple(self.start_dd.options) != tuple(options):
            cur = self.start_dd.value
            self.start_dd.options = options
            self.start_dd.value = cur if cur in options else options[0]
        rows = ["| demo | samples | s | |", "|---|---|---|---|"]
        for i, d in enumerate(demos):
            r, g, b = PALETTE[i % len(PALETTE)]
            dot = f'<span style="color:rgb({r},{g},{b})">●</span>'
            state = ", ".join(x for x, on in (("not saved", d.uid in s.unsaved), ("hidden", d.hidden)) if on)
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
        if s.goal_p is None and not self._dragging_goal:
            gp, gq = self._default_goal()
            self.goal_handle.position, self.goal_handle.wxyz = gp, gq

    # ------------------------------------------------------------------ prediction & ellipsoids
    def _refresh_prediction(self) -> None:
        """Predicted path from the chosen start to the (possibly switched) goal, with ellipsoids."""
        s = self.session
        with s.lock:
            skill = s.skill
            key = (id(skill), None if s.goal_p is None else tuple(np.round(s.goal_p, 4)),
                   None if s.goal_q is None else tuple(np.round(s.goal_q, 4)), s.start_choice,
                   bool(self.cb_ellipsoids.value), s.mode == "playing")
            start = s._start_pose(s.start_choice) if skill is not None else None
            if start is None and skill is not None:
                start = s.sim.ee_pose()
            playing_trace = self._last_trace if s.playback is not None else None
        k_ref = s.train_params["k_p_goal"]
        if skill is None:
            self.scene.draw_path("predicted", None, (0, 0, 0))
            self.scene.draw_ellipsoids(None, None, k_ref)
            return
        if key[-1] and playing_trace is not None and len(playing_trace["t"]) > 2:
            # During playback: ellipsoids along the desired path actually commanded.
            if self.cb_ellipsoids.value and time.perf_counter() - getattr(self, "_last_ell", 0.0) > 0.5:
                self._last_ell = time.perf_counter()
                idx = np.arange(0, len(playing_trace["t"]), 12)
                self.scene.draw_ellipsoids(playing_trace["p_des"][idx], playing_trace["K_p"][idx], k_ref)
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
                    idx = np.arange(0, len(pred["p"]), max(len(pred["p"]) // 14, 1))
                    self.scene.draw_ellipsoids(pred["p"][idx], pred["K_p"][idx], k_ref)
                else:
                    self.scene.draw_ellipsoids(None, None, k_ref)
            except Exception as exc:  # noqa: BLE001 - a drawing aid only
                s.notify("warning", f"Could not predict the path: {type(exc).__name__}: {exc}")
            finally:
                self._prediction_busy = False

        threading.Thread(target=work, name="sdsrm-predict", daemon=True).start()

    # --------------------------------------------------------------------------- teaching view
    def _refresh_teaching(self) -> None:
        s = self.session
        with s.lock:
            skill = s.skill
            prepared = s.skill_demos_prepared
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
        self.teaching.show(data, int(s.train_params["n_components"]))
        self.teach_md.content = EXPLANATION.format(part=part, unit=data.unit, gain=data.gain,
                                                   k=int(s.train_params["n_components"]))

    # ------------------------------------------------------------------------------- plots
    def _update_plots(self, tr: dict[str, np.ndarray]) -> None:
        t = tr["t"]
        if len(t) < 2:
            return
        step = max(len(t) // 400, 1)
        sl = slice(None, None, step)
        pa, pd, qa = tr["p_act"][sl], tr["p_des"][sl], tr["q_act"][sl]
        tt = t[sl]
        lam = np.linalg.eigvalsh(0.5 * (tr["K_p"][sl] + np.swapaxes(tr["K_p"][sl], -1, -2)))
        self.plot_p.data = (tt, pa[:, 0], pa[:, 1], pa[:, 2], pd[:, 0], pd[:, 1], pd[:, 2])
        self.plot_q.data = (tt, qa[:, 0], qa[:, 1], qa[:, 2], qa[:, 3])
        self.plot_k.data = (tt, lam[:, 0], lam[:, 1], lam[:, 2])
