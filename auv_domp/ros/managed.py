"""What the two managed (lifecycle) nodes share: the state label their diagnostics report,
the reason of the last failed transition, and the entities created at configure, destroyed
at cleanup, shutdown and error."""

from __future__ import annotations

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn


class Managed:
    """Mixin before ``LifecycleNode`` in a node's bases; call :meth:`_init_managed` first.

    Attributes
    ----------
    active : the node publishes its output (commands, estimates) only while True.
    lifecycle_state : label of the state, for the diagnostics.
    last_error : why the last transition failed ('' for none).
    """

    def _init_managed(self) -> None:
        self.active = False
        self.lifecycle_state = 'unconfigured'
        self.last_error = ''
        self._entities: list = []  # (destroy function, entity) created at configure

    def _entered(self, label: str) -> TransitionCallbackReturn:
        self.lifecycle_state = label
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        """Destroy what configure created."""
        for destroy, entity in self._entities:
            destroy(entity)
        self._entities = []

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition raised or failed: what configure created is dropped, the node goes to
        unconfigured, and the reason stays in the diagnostics (``last_error``)."""
        self.active = False
        self._release()
        self.last_error = self.last_error or 'a transition failed'
        self.get_logger().error(f'lifecycle error ({self.last_error}): unconfigured')
        return self._entered('unconfigured')
