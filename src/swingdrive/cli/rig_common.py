"""What the rig commands share: reading a recording's options, the config, refusing to overwrite an input.

``rig analyze/compare/identify`` (:mod:`swingdrive.cli.rig_cmds`), ``rig hysteresis/bidirectional/
simulate-test`` (:mod:`swingdrive.cli.rigtest_cmds`) and ``datasheet`` (:mod:`swingdrive.cli.datasheet_cmds`)
read recordings with the same options (``--time-col``, ``--input-lines``, ``--gap-factor`` ...), mapped here
to a :class:`~swingdrive.rig.sources.ReadOptions`; and none of them may write over one of its inputs.
"""

from __future__ import annotations

import os

from swingdrive.cli.common import bounded_number, load_config_warned
from swingdrive.exceptions import ConfigError


def add_read_options(p) -> None:
    """The options of reading a recording (columns, encoders, format, repair thresholds), as a group of ``p``."""
    g = p.add_argument_group("reading the recording")
    g.add_argument("--format", dest="file_format", choices=("auto", "csv", "parquet"), default="auto", help="file format (default: from the name, checked against the content)")
    g.add_argument("--time-col", default="time_s", help="time column [s] (default time_s)")
    g.add_argument("--no-time", action="store_true", help="the file has no time column: use --sample-rate-hz")
    g.add_argument("--input-col", default=None, help="input angle column (default input_deg, or input_counts with --input-lines)")
    g.add_argument("--output-col", default=None, help="output angle column (default output_deg, or output_counts with --output-lines)")
    g.add_argument("--torque-col", default=None, help="torque column [N m] (default torque_Nm if present)")
    g.add_argument("--input-lines", type=bounded_number("--input-lines", integer=True, minimum=1, maximum=10**9), default=None, help="the input column holds encoder counts: grating lines per revolution")
    g.add_argument("--output-lines", type=bounded_number("--output-lines", integer=True, minimum=1, maximum=10**9), default=None, help="the output column holds encoder counts: grating lines per revolution")
    g.add_argument("--counts-per-line", type=bounded_number("--counts-per-line", integer=True, minimum=1, maximum=10**6), default=1, help="counts per line after interpolation/quadrature (default 1: lines = counts per revolution)")
    g.add_argument("--counter-bits", type=int, default=None, help="width of the encoder counters [bit] (default: detect overflows)")
    g.add_argument("--invert-output", action="store_true", help="the output encoder counts the other way round")
    g.add_argument("--sample-rate-hz", type=bounded_number("--sample-rate-hz", unit="Hz", minimum=0, min_inclusive=False), default=None, help="sample rate [Hz] when the file has no time column")
    g.add_argument("--chunk-rows", type=bounded_number("--chunk-rows", integer=True, minimum=1), default=None, help="rows read per chunk (default 262144)")
    g.add_argument("--gap-factor", type=bounded_number("--gap-factor", minimum=1, min_inclusive=False), default=None, help="a time step above this many sample periods is a gap (default 4)")
    g.add_argument("--max-bad-fraction", type=bounded_number("--max-bad-fraction", minimum=0, maximum=0.999999), default=None, help="largest fraction of dropped rows accepted (default 0.05)")
    g.add_argument("--quiet", "-q", action="store_true", help="no progress bar")


def read_options(args):
    """The :class:`~swingdrive.rig.sources.ReadOptions` of the options added by :func:`add_read_options`."""
    from swingdrive.rig.sources import DEFAULT_CHUNK_ROWS, GAP_FACTOR, MAX_BAD_FRACTION, Encoder, ReadOptions

    if args.counter_bits is not None and not 8 <= args.counter_bits <= 64:
        raise ConfigError(f"--counter-bits={args.counter_bits}: must be an integer from 8 to 64")
    enc_in = Encoder(args.input_lines, args.counts_per_line, args.counter_bits)
    enc_out = Encoder(args.output_lines, args.counts_per_line, args.counter_bits)
    return ReadOptions(
        time_col=None if args.no_time else args.time_col,
        input_col=args.input_col,
        output_col=args.output_col,
        torque_col=args.torque_col,
        input_encoder=enc_in,
        output_encoder=enc_out,
        sample_rate_hz=args.sample_rate_hz,
        file_format=args.file_format,
        chunk_rows=args.chunk_rows or DEFAULT_CHUNK_ROWS,
        invert_output=args.invert_output,
        gap_factor=GAP_FACTOR if args.gap_factor is None else args.gap_factor,
        max_bad_fraction=MAX_BAD_FRACTION if args.max_bad_fraction is None else args.max_bad_fraction,
    )


def config_of(args):
    """The config of ``args.config`` (None: the paper's drive, no errors), its warnings on stderr."""
    return load_config_warned(getattr(args, "config", None))


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def refuse_overwrite(outputs, inputs) -> None:
    """No output may be one of the inputs (the recordings, the spec, the config): refuse before any work."""
    for o_name, o in outputs:
        for i_name, i in inputs:
            if o is not None and i is not None and _same_file(o, i):
                raise ConfigError(f"{o_name}={str(o)!r}: is the same file as {i_name}; choose another output name "
                                  f"(an input is never overwritten)")
