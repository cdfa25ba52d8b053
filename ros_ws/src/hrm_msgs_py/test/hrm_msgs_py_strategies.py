"""Hypothesis strategies shared by the hrm_msgs_py tests (UDP payloads of every type)."""

from hypothesis import strategies as st

from hrm_msgs_py import protocol as rp

u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFFFFFF)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
seven = st.tuples(*[finite] * 7)
faults = st.integers(0, 0x7F).map(rp.JointFault)
seven_faults = st.tuples(*[faults] * 7)
health = st.builds(rp.BusHealth, u16, u16, u16, u16)
joint_mask = st.integers(0, 127)

text = st.text(max_size=200)
payloads = st.one_of(
    st.builds(
        lambda t, c, d: rp.TaskChunk(t, c[0], c[1], d),
        u32,
        st.integers(1, 50).flatmap(lambda n: st.tuples(st.integers(0, n - 1), st.just(n))),
        st.binary(max_size=300),
    ),
    *(st.builds(cls, u32) for cls in (rp.Start, rp.Pause, rp.Resume, rp.Stop, rp.Heartbeat)),
    st.just(rp.EStop()),
    st.builds(
        rp.ObstacleUpdate,
        u32,
        u16,
        st.tuples(finite, finite, finite),
        st.tuples(finite, finite, finite),
    ),
    st.builds(rp.Ack, u32, st.integers(0, 255)),
    st.builds(rp.Nak, u32, st.integers(0, 255), text),
    st.builds(rp.JointCommandSet, finite, seven, seven, joint_mask),
    st.builds(
        rp.JointTelemetrySet,
        finite,
        seven,
        seven,
        seven_faults,
        st.sampled_from(list(rp.RigState)),
    ),
    st.builds(
        rp.Status,
        u32,
        st.sampled_from(list(rp.TaskState)),
        st.floats(0.0, 1.0),
        finite,
        st.floats(0.0, 1e3),
        text,
    ),
)
