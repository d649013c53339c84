/* ------------------------------------------------------------------------
 * Which copies of the generated step functions a build of the FMU carries.
 *
 * A portable FMU library is built for plain x86-64 (SSE2), which loses a
 * fifth of the speed of the box's RK4 step against -march=native (8.2 vs
 * 6.7 us per step measured, docs/fmu.md; -O3 gains nothing).  So, with
 * GCC 12 or later on x86-64, it carries the generated units a second time,
 * compiled for x86-64-v3 (AVX2; the FMA instructions stay unused, as
 * -ffp-contract=off keeps every product rounded), under names ending in
 * _v3 (<variant>_v3.c, <variant>_driven_v3.c, rendered by `cranegen fmu`),
 * and cranegen_step.c picks one copy per crane at cranegen_create from the
 * CPU it runs on: the same operations either way, so the same numbers.
 * CRANEGEN_KERNELS=x86-64 in the environment forces the plain copy.
 * Other compilers and platforms, a build without the copies (CG_V3_COPY 0 in
 * cranegen_model.h: `cranegen fmu --native`, whose one copy has the CPU's own
 * instructions), or -DCRANEGEN_NO_V3: the plain copy only.  Include
 * cranegen_model.h first.
 * ------------------------------------------------------------------------ */
#ifndef CRANEGEN_KERNELS_H
#define CRANEGEN_KERNELS_H
#if defined(CG_V3_COPY) && CG_V3_COPY && defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    __GNUC__ >= 12 && !defined(CRANEGEN_NO_V3)
#define CG_KERNELS_V3 1
#else
#define CG_KERNELS_V3 0
#endif
#endif
