"""
One event loop for the nodes: a wait set that is cheap per message.

rclpy's ``SingleThreadedExecutor`` gathers every entity of every node, builds a new
``_rclpy.WaitSet``, waits, and then runs *one* callback per ``spin_once``: with about 15
deliveries per lockstep step it rebuilds the wait set and runs its generator and task machinery
15 times per step (36-70 % of each process's CPU in ``make demo``).
:class:`EventLoop` instead:

- builds its wait set **once** (again only when a node gains or loses an entity: the recorder
  subscribes as topics appear, the demo drops its gate subscriptions; checked every
  :data:`REFRESH_PERIOD`, and at once when a handle turns out destroyed) and only re-adds the
  handles before each wait (``rcl_wait`` nulls the ones that were not ready);
- adds the QoS event handlers (incompatible QoS and the like, rclpy's default ones: about two
  per publisher and subscription) only every :data:`EVENTS_PERIOD`: re-adding 44 of them per
  wake-up was about 8 % of sim + controller;
- after each wake-up runs **everything ready**: every ready timer, every queued message of every
  ready subscription (up to :data:`MAX_TAKE` per subscription and wake-up, so one flooding
  topic cannot starve the others), every request, response, guard condition and QoS event;
- waits on timers through rcl, so timers on the node's clock, sim time included, wake it
  without polling: rcl adds a ROS-time timer's own guard condition to the wait set and
  triggers it when ``/clock`` moves past the timer's next call (no busy loop);
- wakes on SIGINT / SIGTERM through rclpy's signal guard condition (when rclpy installed its
  signal handlers) and on :meth:`EventLoop.wake` / :meth:`EventLoop.stop` from any thread;
  after rclpy's handler shut the context down it raises ``ExternalShutdownException``, as the
  executor does, so CONVENTIONS.md item 9's ``main()`` is unchanged.

Private rclpy API used, and why (rclpy 7.1.5, Jazzy; the same calls rclpy's own executors make;
rclpy has no public wait-set class in Jazzy):

- ``rclpy.impl.implementation_singleton.rclpy_implementation`` (``_rclpy``): ``WaitSet``
  (``clear_entities``, ``add_*``, ``wait``, ``get_ready_entities``). Kept across wake-ups.
- ``Subscription.handle.take_message``, ``Timer.handle.is_timer_ready`` / ``call_timer``,
  ``Service.handle.service_take_request``, ``Client.handle.take_response``, as
  ``rclpy.executors.Executor._take_*`` do; ``Subscription._callback_type`` (whether the
  callback wants the message info).
- ``rclpy.signals.SignalHandlerGuardCondition`` (public module, undocumented class).

Callback groups are not consulted (one thread runs everything, as with the single-threaded
executor); coroutine callbacks are run to completion without awaiting futures.

The nodes choose their loop with the ``event_loop`` parameter (:data:`EVENT_LOOPS`;
``waitset``, the default, or ``executor``, rclpy's ``SingleThreadedExecutor``), so both can be
measured in one run (``bench/bench_loop.py``).
"""

import inspect
import time

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.subscription import Subscription
from rclpy.utilities import get_default_context

from .declare import declare_table
from .parameters import EVENT_LOOP_PARAMETERS, EVENT_LOOPS

__all__ = ['EVENT_LOOPS', 'EVENTS_PERIOD', 'EventLoop', 'MAX_TAKE', 'REFRESH_PERIOD',
           'declare_event_loop', 'make_loop', 'spin']

#: most messages taken from one subscription per wake-up [messages]
MAX_TAKE = 1000
#: how often the nodes' entity lists are compared with the wait set's (a new subscription
#: waits at most this long to be waited on; its messages queue meanwhile) [s]
REFRESH_PERIOD = 0.1
#: how often the QoS event handlers (incompatible QoS, lost messages: about two per
#: publisher and subscription, 44 in sim + controller) join the wait set; their events are
#: level-triggered and wait in rmw, so they are only reported up to this late [s]
EVENTS_PERIOD = 0.5

_NS = 1_000_000_000
_InvalidHandle = _rclpy.InvalidHandle
#: what a destroyed entity raises: InvalidHandle, or RCLError when rcl finds its pointer null
_GONE = (_rclpy.InvalidHandle, _rclpy.RCLError)


def _run(result):
    """Run a coroutine returned by a callback to completion (no futures awaited)."""
    if inspect.iscoroutine(result):
        try:
            while True:
                result.send(None)
        except StopIteration as stop:
            return stop.value
    return result


class EventLoop:
    """
    A single-threaded loop over a kept wait set; the drop-in for ``SingleThreadedExecutor``.

    ``add_node``, ``spin``, ``spin_once``, ``spin_until_future_complete`` (used by tests) and
    ``shutdown`` behave as the executor's.
    """

    def __init__(self, *, context=None, min_interval: float = 0.0):
        """
        Make the loop (no nodes yet).

        :param context: the rclpy context (None: the default one)
        :param min_interval: shortest time between the starts of two waits [s]: a node that
            is not latency-bound (the recorder) sleeps the rest, so that more messages are
            taken per wake-up; 0 (the nodes): wait at once
        """
        self._context = get_default_context() if context is None else context
        self.min_interval = min_interval
        self._last_wait = 0.0
        self._nodes = []
        self._wake = GuardCondition(None, None, context=self._context)
        self._sigint = SignalHandlerGuardCondition(self._context)
        self._signature = None
        self._ws = None
        self._stopped = False
        self._next_refresh = 0.0
        self._next_events = 0.0
        #: wake-ups and callbacks run so far (for the benches)
        self.wakeups = 0
        self.callbacks = 0

    # -- nodes ---------------------------------------------------------------------------------

    def add_node(self, node) -> bool:
        """Add a node; return False if it was there already."""
        if node in self._nodes:
            return False
        self._nodes.append(node)
        self._signature = None
        self.wake()
        return True

    def remove_node(self, node) -> None:
        """Remove a node (no effect if it is not there)."""
        if node in self._nodes:
            self._nodes.remove(node)
            self._signature = None
            self.wake()

    def get_nodes(self):
        """Return the nodes in the loop."""
        return list(self._nodes)

    # -- waking and stopping -------------------------------------------------------------------

    def wake(self) -> None:
        """Make a waiting :meth:`spin_once` return (any thread)."""
        try:
            self._wake.trigger()
        except _InvalidHandle:
            pass

    def stop(self) -> None:
        """Make :meth:`spin` return after the current wake-up (any thread, signal handler)."""
        self._stopped = True
        self.wake()

    def shutdown(self, timeout_sec=None) -> bool:
        """Stop and release the loop's guard conditions; return True."""
        self._stopped = True
        self._nodes = []
        self._ws = None
        self._signature = None
        for gc in (self._sigint, self._wake):
            try:
                gc.destroy()
            except (_InvalidHandle, ValueError):
                pass
        return True

    # -- spinning ------------------------------------------------------------------------------

    def spin(self) -> None:
        """Run callbacks until :meth:`stop` or the context shuts down."""
        self._stopped = False
        while not self._stopped:
            self.spin_once()

    def spin_until_future_complete(self, future, timeout_sec=None) -> None:
        """Spin until ``future`` is done or ``timeout_sec`` [s] passed (None: no limit)."""
        end = None if timeout_sec is None else time.monotonic() + timeout_sec
        while not future.done():
            left = None if end is None else end - time.monotonic()
            if left is not None and left <= 0:
                return
            self.spin_once(timeout_sec=left if left is None else min(left, 0.1))

    def spin_once(self, timeout_sec=None) -> int:
        """
        Wait until something is ready (at most ``timeout_sec`` [s]; None: forever), run it all.

        :returns: the number of callbacks run
        :raises ExternalShutdownException: the context was shut down (e.g. by SIGINT)
        """
        if not self._context.ok():
            raise ExternalShutdownException()
        now = time.monotonic()
        if self.min_interval > 0.0:
            rest = self._last_wait + self.min_interval - now
            if rest > 0.0:
                time.sleep(rest if timeout_sec is None or timeout_sec < 0
                           else min(rest, timeout_sec))
                now = time.monotonic()
            self._last_wait = now
        if now >= self._next_refresh or self._signature is None:
            self._next_refresh = now + REFRESH_PERIOD
            self._refresh()
        ws = self._ws
        try:
            self._fill(ws)
        except _GONE:                   # an entity was destroyed: rebuild at once
            self._signature = None
            self._refresh()
            ws = self._ws
            self._fill(ws)
        events = now >= self._next_events
        if events:
            self._next_events = now + EVENTS_PERIOD
            for waitable in self._waitables:
                waitable.add_to_wait_set(ws)
        if timeout_sec is None or timeout_sec < 0:
            timeout_ns = -1
        else:
            timeout_ns = int(timeout_sec * _NS)
        ws.wait(timeout_ns)
        if not self._context.ok():
            raise ExternalShutdownException()
        self.wakeups += 1
        ran = 0
        ready = ws.get_ready_entities('timer')
        if ready:
            ran += self._run_timers(ready)
        ready = ws.get_ready_entities('subscription')
        if ready:
            ran += self._run_subscriptions(ready)
        ready = ws.get_ready_entities('service')
        if ready:
            ran += self._run_services(ready)
        ready = ws.get_ready_entities('client')
        if ready:
            ran += self._run_clients(ready)
        ready = ws.get_ready_entities('guard_condition')
        if ready:
            for ptr in ready:
                gc = self._guards.get(ptr)
                if gc is not None and gc.callback is not None:
                    _run(gc.callback())
                    ran += 1
        if events:
            for waitable in self._waitables:
                if waitable.is_ready(ws):
                    _run(waitable.execute(waitable.take_data()))
                    ran += 1
        self.callbacks += ran
        return ran

    def _fill(self, ws):
        ws.clear_entities()
        for handle in self._sub_handles:
            ws.add_subscription(handle)
        for handle in self._timer_handles:
            ws.add_timer(handle)
        for handle in self._srv_handles:
            ws.add_service(handle)
        for handle in self._cli_handles:
            ws.add_client(handle)
        for handle in self._gc_handles:
            ws.add_guard_condition(handle)

    # -- internals -----------------------------------------------------------------------------

    def _current_signature(self):
        ids = []
        for node in self._nodes:
            ids.append(id(node))
            ids.extend(map(id, node.subscriptions))
            ids.append(-1)
            ids.extend(map(id, node.timers))
            ids.append(-2)
            ids.extend(map(id, node.services))
            ids.append(-3)
            ids.extend(map(id, node.clients))
            ids.append(-4)
            ids.extend(map(id, node.guards))
            ids.append(-5)
            ids.extend(map(id, node.waitables))
        return tuple(ids)

    def _refresh(self):
        """(Re)build the wait set when the nodes' entities changed."""
        signature = self._current_signature()
        if signature == self._signature:
            return
        subs, timers, srvs, clis, guards, waitables = [], [], [], [], [], []
        for node in self._nodes:
            subs.extend(node.subscriptions)
            timers.extend(node.timers)
            srvs.extend(node.services)
            clis.extend(node.clients)
            guards.extend(node.guards)
            waitables.extend(node.waitables)
        guards_all = guards + [self._wake, self._sigint]
        n_events = 0
        n_extra = [0, 0, 0, 0, 0]   # subs, guards, timers, clients, services
        for waitable in waitables:
            count = waitable.get_num_entities()
            n_events += count.num_events
            n_extra[0] += count.num_subscriptions
            n_extra[1] += count.num_guard_conditions
            n_extra[2] += count.num_timers
            n_extra[3] += count.num_clients
            n_extra[4] += count.num_services
        self._subs = {s.handle.pointer: s for s in subs}
        self._timers = {t.handle.pointer: t for t in timers}
        self._srvs = {s.handle.pointer: s for s in srvs}
        self._clis = {c.handle.pointer: c for c in clis}
        self._guards = {g.handle.pointer: g for g in guards}
        self._sub_handles = [s.handle for s in subs]
        self._timer_handles = [t.handle for t in timers]
        self._srv_handles = [s.handle for s in srvs]
        self._cli_handles = [c.handle for c in clis]
        self._gc_handles = [g.handle for g in guards_all]
        self._waitables = waitables
        self._with_info = {s.handle.pointer for s in subs
                           if getattr(s, '_callback_type', None)
                           is Subscription.CallbackType.WithMessageInfo}
        with self._context.handle:
            self._ws = _rclpy.WaitSet(
                len(subs) + n_extra[0], len(guards_all) + n_extra[1], len(timers) + n_extra[2],
                len(clis) + n_extra[3], len(srvs) + n_extra[4], n_events, self._context.handle)
        self._signature = signature

    def _run_timers(self, ready):
        ran = 0
        for ptr in ready:
            tmr = self._timers.get(ptr)
            if tmr is None:
                continue
            try:
                if not tmr.handle.is_timer_ready():     # a cancelled timer (rcl quirk)
                    continue
                tmr.handle.call_timer()
            except _GONE:
                self._signature = None
                continue
            _run(tmr.callback())
            ran += 1
        return ran

    def _run_subscriptions(self, ready):
        ran = 0
        for ptr in ready:
            sub = self._subs.get(ptr)
            if sub is None:
                continue
            take = sub.handle.take_message
            msg_type, raw, callback = sub.msg_type, sub.raw, sub.callback
            with_info = ptr in self._with_info
            for _ in range(MAX_TAKE):
                try:
                    taken = take(msg_type, raw)
                except _GONE:               # destroyed by a callback in this wake-up
                    self._signature = None
                    break
                if taken is None:
                    break
                _run(callback(*taken) if with_info else callback(taken[0]))
                ran += 1
        return ran

    def _run_services(self, ready):
        ran = 0
        for ptr in ready:
            srv = self._srvs.get(ptr)
            if srv is None:
                continue
            while True:
                try:
                    request, header = srv.handle.service_take_request(srv.srv_type.Request)
                except _GONE:
                    self._signature = None
                    break
                if header is None:
                    break
                response = _run(srv.callback(request, srv.srv_type.Response()))
                srv.send_response(response, header)
                ran += 1
        return ran

    def _run_clients(self, ready):
        ran = 0
        for ptr in ready:
            cli = self._clis.get(ptr)
            if cli is None:
                continue
            while True:
                try:
                    header, response = cli.handle.take_response(cli.srv_type.Response)
                except _GONE:
                    self._signature = None
                    break
                if header is None:
                    break
                try:
                    future = cli.get_pending_request(header.request_id.sequence_number)
                except KeyError:            # the request was cancelled
                    continue
                future.set_result(response)
                ran += 1
        return ran


def declare_event_loop(node) -> str:
    """
    Declare the ``event_loop`` parameter on ``node`` (if not yet) and return its value.

    The row is :data:`~moto_sim_node.runtime.parameters.EVENT_LOOP_PARAMETERS`.

    :raises StartupError: the value is not one of :data:`EVENT_LOOPS`
    """
    if not node.has_parameter('event_loop'):
        return declare_table(node, EVENT_LOOP_PARAMETERS)['event_loop']
    return node.get_parameter('event_loop').value


def make_loop(node):
    """
    Return a loop holding ``node``: :class:`EventLoop` or ``SingleThreadedExecutor``.

    The choice is the node's ``event_loop`` parameter (declared here if the node did not).
    """
    kind = declare_event_loop(node)
    loop = EventLoop(context=node.context) if kind == 'waitset' else \
        SingleThreadedExecutor(context=node.context)
    loop.add_node(node)
    return loop


def spin(node) -> None:
    """Spin ``node`` in the loop its ``event_loop`` parameter names, until shutdown."""
    loop = make_loop(node)
    try:
        loop.spin()
    finally:
        loop.shutdown()
