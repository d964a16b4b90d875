"""The learner's session services: what a person (or the demo) asks of a running learner.

~/set_mode, ~/save_models and ~/load_models, ~/pause and ~/end_episode, each one
call of the library's LearnerSession or its model I/O, answered with its
(success, message) and logged. After a change a person watches (mode, pause)
the learner publishes its status at once, not at the next tick.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from std_srvs.srv import SetBool, Trigger

from taspl_core.method import learner_session as session
from taspl_msgs.srv import ModelIO, SetMode


class SessionServices:
    """The services of `learner` (a nodes.learner.Learner)."""

    def __init__(self, learner: Any) -> None:
        self.learner = learner
        learner.create_service(SetMode, "~/set_mode", self._on_set_mode)
        learner.create_service(ModelIO, "~/save_models", self._model_service(session.save_models))
        learner.create_service(ModelIO, "~/load_models", self._model_service(session.load_models))
        learner.create_service(SetBool, "~/pause", self._on_pause)
        learner.create_service(Trigger, "~/end_episode", self._on_end_episode)

    def answer(self, response: Any, result: tuple[bool, str]) -> Any:
        """Fill a service's response from the library's (success, message), and log it."""
        response.success, response.message = result
        if response.success:
            self.learner.get_logger().info(response.message)
        else:  # rclpy's loggers want one severity per call site
            self.learner.get_logger().warning(response.message)
        return response

    def _on_set_mode(self, request: SetMode.Request, response: SetMode.Response):
        self.answer(response, self.learner.session.set_mode(request.mode))
        self.learner.publish_status(None)
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response):
        learner = self.learner
        self.answer(response, learner.session.pause(request.data))
        learner.publish_status(None)
        if not learner.session.paused:
            learner.resume()
        return response

    def _on_end_episode(self, request: Trigger.Request, response: Trigger.Response):
        """At the next state; paused on a held state (nothing in flight), at once."""
        learner = self.learner
        self.answer(response, learner.session.request_end())
        if response.success and learner.session.holding:
            state, _ = learner.session.release(lockstep=True)
            learner.tick(state, None)  # ends the episode at it: the end was asked for
        return response

    def _model_service(self, io):
        """~/save_models or ~/load_models: `io(agent, folder, which)` on the request's folder."""

        def serve(request: ModelIO.Request, response: ModelIO.Response):
            where = Path(request.path or self.learner.cfg.checkpoint_dir)
            return self.answer(response, io(self.learner.agent, where, request.which))

        return serve
