"""C from a CasADi SX Function's instruction list: one lane loop per function, for any real type.

The batched kernel, the single-run path and the exported C package all run the generated model through
code emitted here (`rollersim.kernel.batched`, `rollersim.export.c_package`). Each function becomes::

    static void name(const real *in0, ..., real *out0, ...)
    {
        <instructions that depend on uniform inputs only, once>
        for (l = 0; l < LANES; ++l) { <the other instructions, per lane> }
    }

*Lane* inputs and every output are struct-of-arrays, element ``nz`` of lane ``l`` at ``[nz * LANES + l]``;
*uniform* inputs (the load, the time step: shared by all lanes) are plain ``[nz]``. With ``simd=True`` the
lane loop carries ``#pragma omp simd`` and calls ``rs_sin`` etc. (`vector_math`), so that GCC
(``-O3 -fopenmp-simd -fno-math-errno -mavx2``) vectorises the whole step and calls glibc's vector math
library (libmvec); elementwise, every lane of a block runs the same instructions, whatever its position.

In the ``float`` flavour every literal carries an ``f`` suffix and every math call its ``f`` variant, so
that nothing is promoted to double (the exported float package builds with ``-Wdouble-promotion``).
"""

from __future__ import annotations

import math

import casadi as ca

#: C text of each supported unary / binary operation; {0}, {1} are operands, {f} the float suffix of
#: math functions ("" for double, "f" for float), {one}/{two} typed literals.
_OPS: dict[int, str] = {
    ca.OP_ASSIGN: "{0}",
    ca.OP_ADD: "{0} + {1}",
    ca.OP_SUB: "{0} - {1}",
    ca.OP_MUL: "{0} * {1}",
    ca.OP_DIV: "{0} / {1}",
    ca.OP_NEG: "-{0}",
    ca.OP_TWICE: "{two} * {0}",
    ca.OP_SQ: "{0} * {0}",
    ca.OP_INV: "{one} / {0}",
    ca.OP_SQRT: "sqrt{f}({0})",
    ca.OP_EXP: "exp{f}({0})",
    ca.OP_LOG: "log{f}({0})",
    ca.OP_SIN: "sin{f}({0})",
    ca.OP_COS: "cos{f}({0})",
    ca.OP_TAN: "tan{f}({0})",
    ca.OP_TANH: "tanh{f}({0})",
    ca.OP_FABS: "fabs{f}({0})",
    ca.OP_POW: "pow{f}({0}, {1})",
    ca.OP_CONSTPOW: "pow{f}({0}, {1})",
    ca.OP_ATAN2: "atan2{f}({0}, {1})",
    ca.OP_FMIN: "fmin{f}({0}, {1})",
    ca.OP_FMAX: "fmax{f}({0}, {1})",
    # casadi_sign returns x itself at 0 (and NaN); (x > 0) - (x < 0) is 0 there. Both give zero friction
    # at rest, and the comparison form has no branch, which keeps the lane loop vectorisable.
    ca.OP_SIGN: "({real})(({0} > 0) - ({0} < 0))",
}
#: Math functions declared for SIMD calls (libmvec has vector variants of each).
SIMD_MATH = ("sin", "cos", "tanh", "exp", "log", "tan")


class EmitError(ValueError):
    """The Function uses an operation this emitter does not translate."""


def literal(value: float, real: str) -> str:
    """A C literal of type `real` (``double`` or ``float``) for `value`; finite values only."""
    v = float(value)
    if not math.isfinite(v):
        raise EmitError(f"non-finite constant {v} in a generated function")
    text = repr(v)  # shortest round-trip form of the double, always with '.' or an exponent
    return f"{text}f" if real == "float" else text


def vector_math(lanes: int, real: str = "double") -> str:
    """Declarations of the ``rs_*`` math functions that ``simd=True`` code calls (GNU C, x86-64 AVX2 host).

    With several lanes each ``rs_sin`` is the libm function itself (``__asm__`` label) declared
    ``omp declare simd``, so that GCC's vectorised loop calls glibc's AVX2 variant ``_ZGVdN4v_sin``. With
    one lane (the single-run path) ``rs_sin(x)`` calls that same vector variant on x broadcast to four
    lanes: both flavours then compute sin, cos, tanh, … by the same code, and give the same bits.
    """
    suffix, width = ("f", 8) if real == "float" else ("", 4)
    lines = [f"typedef {real} rs_vec __attribute__((vector_size(32)));"] if lanes == 1 else []
    for fn in SIMD_MATH:
        if lanes > 1:
            lines += [
                f"#pragma omp declare simd notinbranch simdlen({width})",
                f'{real} rs_{fn}({real}) __asm__("{fn}{suffix}");',
            ]
        else:
            vec = f"_ZGVdN{width}v_{fn}{suffix}"
            lines += [
                f"rs_vec {vec}(rs_vec);",
                f"static inline {real} rs_{fn}({real} x)",
                f"{{ rs_vec v = {{{', '.join(['x'] * width)}}}; return {vec}(v)[0]; }}",
            ]
    return "\n".join(lines)


def emit_function(
    fn: ca.Function,
    cname: str,
    *,
    uniform: frozenset[int] = frozenset(),
    real: str = "double",
    ctype: str | None = None,
    lanes: str = "LANES",
    simd: bool = False,
    static: bool = True,
) -> str:
    """C source of `fn` as a function ``cname(in..., out...)`` over `lanes` lanes (see the module doc).

    Parameters
    ----------
    fn : casadi.Function
        An SXFunction (dense inputs and outputs).
    cname : str
        Name of the C function; its parameters are named after ``fn.name_in()`` / ``fn.name_out()``.
    uniform : frozenset of int
        Indices of the inputs shared by all lanes.
    real : {"double", "float"}
        Floating-point precision (literals, math functions).
    ctype : str, optional
        The C type name of the code (default `real`; e.g. a typedef of it).
    lanes : str
        C expression of the lane count (a macro or a literal). With ``"1"`` the code is plain scalar C:
        no lane loop, element ``nz`` at ``[nz]``.
    simd : bool
        Call the ``rs_*`` math of `vector_math` and, with several lanes, vectorise the lane loop (GNU C,
        OpenMP SIMD): host kernels only, never the C99 export.
    static : bool
        Emit a ``static`` function (file scope), else an external one.
    """
    if not fn.is_a("SXFunction"):
        raise EmitError(f"{fn.name()} is not an SXFunction")
    for i in range(fn.n_in()):
        if not fn.sparsity_in(i).is_dense():
            raise EmitError(f"{fn.name()}: input {fn.name_in(i)} is sparse")
    for i in range(fn.n_out()):
        if not fn.sparsity_out(i).is_dense():
            raise EmitError(f"{fn.name()}: output {fn.name_out(i)} is sparse")
    f = "f" if real == "float" else ""
    prefix = "rs_" if simd else ""
    ctype = ctype or real
    typed = {"one": literal(1.0, real), "two": literal(2.0, real), "real": ctype}
    scalar = lanes == "1"

    def lane(name: str, nz: int) -> str:
        return f"{name}[{nz}]" if scalar else f"{name}[{nz} * {lanes} + l]"

    names_in = [f"in_{n}" for n in fn.name_in()]
    names_out = [f"out_{n}" for n in fn.name_out()]
    head: list[str] = []  # uniform instructions, run once per call
    body: list[str] = []  # lane instructions
    ref: dict[int, str] = {}  # work slot -> C expression of its current value in a lane
    uni: dict[int, bool] = {}  # work slot -> whether its current value is uniform
    declared: set[int] = set()
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins, outs = fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_INPUT:
            i, nz = ins
            uniform_in = i in uniform
            ref[outs[0]] = f"{names_in[i]}[{nz}]" if uniform_in else lane(names_in[i], nz)
            uni[outs[0]] = uniform_in
            continue
        if op == ca.OP_OUTPUT:
            i, nz = outs
            body.append(f"{lane(names_out[i], nz)} = {ref[ins[0]]};")
            continue
        if op == ca.OP_CONST:
            ref[outs[0]] = literal(fn.instruction_constant(k), real)
            uni[outs[0]] = True
            continue
        if op not in _OPS:
            raise EmitError(f"{fn.name()}: operation {op} of instruction {k} has no C translation")
        template = _OPS[op]
        if prefix and template.split("{f}")[0] in SIMD_MATH:
            template = prefix + template
        expr = template.format(*(ref[s] for s in ins), f=f, **typed)
        o = outs[0]
        if all(uni[s] for s in ins):
            name = f"u{k}"
            head.append(f"const {ctype} {name} = {expr};")
            ref[o], uni[o] = name, True
        else:
            name = f"w{o}"
            decl = "" if o in declared else f"{ctype} "
            declared.add(o)
            body.append(f"{decl}{name} = {expr};")
            ref[o], uni[o] = name, False
    params = [f"const {ctype} *restrict {n}" for n in names_in] + [f"{ctype} *restrict {n}" for n in names_out]
    # One flat block: a slot declared once stays in scope for every later instruction.
    lines = [f"{'static ' if static else ''}void {cname}({', '.join(params)})", "{"]
    lines += [f"    {h}" for h in head]
    if scalar:
        lines += [f"    {b}" for b in body]
    else:
        lines += ["    int l;"]
        lines += ["#pragma omp simd"] if simd else []
        lines += [f"    for (l = 0; l < {lanes}; ++l) {{"]
        lines += [f"        {b}" for b in body]
        lines += ["    }"]
    lines += ["}"]
    # Empty inputs and outputs (a model without harmonics) are never indexed: say so to the compiler.
    unused = [n for n in names_in + names_out if not any(n + "[" in line for line in lines)]
    if unused:
        lines.insert(2, "    " + " ".join(f"(void){n};" for n in unused))
    return "\n".join(lines) + "\n"
