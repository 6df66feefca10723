"""Simulator control through the standard simulation_interfaces services, as a ROS user scripts
it: pause, step exactly N (the reply when they are done), read the state, the clock and the
cloud; reset and stop."""

import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from rosgraph_msgs.msg import Clock
from simulation_interfaces.msg import Result, SimulationState, SimulatorFeatures
from simulation_interfaces.srv import GetSimulationState, GetSimulatorFeatures, ResetSimulation, SetSimulationState, StepSimulation

from test_node import CPU, call, get_param

CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)


def secs(t):
    return t.sec + t.nanosec * 1e-9


class Sim:
    """The node's control services and its /clock."""

    def __init__(self, ros):
        self.ros = ros
        self.clocks = []
        ros.node.create_subscription(Clock, "/clock", lambda m: self.clocks.append(secs(m.clock)), CLOCK_QOS)

    def set_state(self, state):
        req = SetSimulationState.Request(state=SimulationState(state=state))
        return call(self.ros, SetSimulationState, "/set_simulation_state", req).result

    def state(self):
        r = call(self.ros, GetSimulationState, "/get_simulation_state", GetSimulationState.Request())
        assert r.result.result == Result.OK
        return r.state.state

    def step(self, n):
        return call(self.ros, StepSimulation, "/step_simulation", StepSimulation.Request(steps=n), timeout=60).result

    def settled_clock(self, count=10):
        """The clock once `count` messages in a row after now show one value (it stands still)."""
        def still():
            tail = self.clocks[n0:]
            return len(tail) >= count and len(set(tail[-count:])) == 1
        n0 = len(self.clocks)
        self.ros.spin_until(still, 10, f"{count} equal /clock messages")
        return self.clocks[-1]


def test_pause_step_exactly_n_and_the_clock_stands_still(ros, start_node):
    sim = Sim(ros)
    start_node(*CPU, "--ros-args", "-p", "use_sim_time:=true")
    ros.listen()
    features = set(call(ros, GetSimulatorFeatures, "/get_simulator_features", GetSimulatorFeatures.Request()).features.features)
    assert {SimulatorFeatures.SIMULATION_STATE_GETTING, SimulatorFeatures.SIMULATION_STATE_SETTING, SimulatorFeatures.SIMULATION_STATE_PAUSE,
            SimulatorFeatures.STEP_SIMULATION_SINGLE, SimulatorFeatures.STEP_SIMULATION_MULTIPLE, SimulatorFeatures.SIMULATION_RESET} <= features
    assert sim.state() == SimulationState.STATE_PLAYING
    assert sim.set_state(SimulationState.STATE_PAUSED).result == Result.OK
    assert sim.state() == SimulationState.STATE_PAUSED
    t0 = sim.settled_clock()
    dt = np.float32(get_param(ros, "dt"))
    # The step count once two stats messages after the pause agree.
    n0 = len(ros.stats)
    ros.spin_until(lambda: len(ros.stats) >= n0 + 2 and ros.stats[-1].step == ros.stats[-2].step, 10, "stats while paused")
    step0 = ros.stats[-1].step
    # Exactly 100 steps, and the reply only once they are done.
    r = sim.step(100)
    assert r.result == Result.OK, r.error_message
    t1 = sim.settled_clock()
    assert round((t1 - t0) / float(dt)) == 100, (t0, t1, dt)
    ros.spin_until(lambda: ros.stats[-1].step == step0 + 100, 5, f"stats at step {step0 + 100}")
    # The next cloud carries the stepped state's time.
    after = ros.clouds[-1][0]
    ros.spin_until(lambda: ros.clouds[-1][0] > after and abs(secs(ros.clouds[-1][1].header.stamp) - t1) < 1e-6, 10, "a cloud of the stepped state")
    # Refusals carry the standard's codes and a reason, and change nothing.
    assert sim.step(0).result == Result.OPERATION_FAILED
    assert sim.set_state(SimulationState.STATE_PAUSED).result == SetSimulationState.Response.ALREADY_IN_TARGET_STATE
    assert sim.set_state(SimulationState.STATE_PLAYING).result == Result.OK
    r = sim.step(5)
    assert r.result == Result.OPERATION_FAILED and "pause" in r.error_message, r
    ros.spin_until(lambda: sim.clocks[-1] > t1 + 0.01, 10, "the clock running again")


def test_reset_and_stop(ros, start_node):
    sim = Sim(ros)
    start_node(*CPU, "--ros-args", "-p", "use_sim_time:=true")
    ros.listen()
    ros.spin_until(lambda: sim.clocks and sim.clocks[-1] > 0.2, 20, "0.2 s of simulated time")
    r = call(ros, ResetSimulation, "/reset_simulation", ResetSimulation.Request(scope=ResetSimulation.Request.SCOPE_TIME)).result
    assert r.result == Result.OK
    n0 = len(sim.clocks)
    ros.spin_until(lambda: any(t < 0.1 for t in sim.clocks[n0:]), 10, "the clock back near 0")
    # Stopped: paused at the start, time 0, particles back to the grid reset.
    assert sim.set_state(SimulationState.STATE_STOPPED).result == Result.OK
    assert sim.state() == SimulationState.STATE_STOPPED
    assert sim.settled_clock() == 0.0
    # Stepping a stopped simulation starts it paused.
    assert sim.step(10).result == Result.OK
    assert sim.state() == SimulationState.STATE_PAUSED
    dt = float(np.float32(get_param(ros, "dt")))
    assert round(sim.settled_clock() / dt) == 10
