"""Hypothesis strategies shared by the hrm_msgs_py tests (UDP payloads of every type)."""

from hypothesis import strategies as st

from hrm_msgs_py.protocol import ground_bus, states, udp

u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFFFFFF)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
seven = st.tuples(*[finite] * 7)
faults = st.integers(0, 0x7F).map(states.JointFault)
seven_faults = st.tuples(*[faults] * 7)
health = st.builds(ground_bus.BusHealth, u16, u16, u16, u16)
joint_mask = st.integers(0, 127)

text = st.text(max_size=200)
payloads = st.one_of(
    st.builds(
        lambda t, c, d: udp.TaskChunk(t, c[0], c[1], d),
        u32,
        st.integers(1, 50).flatmap(lambda n: st.tuples(st.integers(0, n - 1), st.just(n))),
        st.binary(max_size=300),
    ),
    *(st.builds(cls, u32) for cls in (udp.Start, udp.Pause, udp.Resume, udp.Stop, udp.Heartbeat)),
    st.just(udp.EStop()),
    st.builds(
        udp.ObstacleUpdate,
        u32,
        u16,
        st.tuples(finite, finite, finite),
        st.tuples(finite, finite, finite),
    ),
    st.builds(udp.Ack, u32, st.integers(0, 255)),
    st.builds(udp.Nak, u32, st.integers(0, 255), text),
    st.builds(udp.JointCommandSet, finite, seven, seven, joint_mask),
    st.builds(
        udp.JointTelemetrySet,
        finite,
        seven,
        seven,
        seven_faults,
        st.sampled_from(list(states.RigState)),
    ),
    st.builds(
        udp.Status,
        u32,
        st.sampled_from(list(states.TaskState)),
        st.floats(0.0, 1.0),
        finite,
        st.floats(0.0, 1e3),
        text,
    ),
)
