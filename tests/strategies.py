"""Hypothesis strategies shared by the property tests."""

from hypothesis import strategies as st


@st.composite
def design_kwargs(draw):
    """Designs near the paper's proportions: r0 + r drawn inside the fit interval, about half valid."""
    zh = draw(st.integers(1, 3))
    zk = draw(st.integers(zh + 1, 30))
    rc = draw(st.floats(30.0, 120.0))
    l = rc * draw(st.floats(0.1, 0.45))
    rb = (rc - l) + draw(st.floats(0.05, 0.6)) * 2.0 * l
    r = rb * draw(st.floats(0.03, 0.15))
    return dict(
        ring_teeth=zk,
        waves=zh,
        distribution_radius=rc,
        rod_length=l,
        base_radius=rb - r,
        roller_radius=r,
        swing_coefficient=draw(st.floats(0.02, 0.5)),
        motion_law=draw(st.sampled_from(["harmonic", "cycloidal", "quintic"])),
        ring_rotation=draw(st.sampled_from(["same", "opposite"])),
    )
