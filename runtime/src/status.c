/* Status texts, version, ABI and build sizes, and small shared helpers. */
#include <math.h>
#include <string.h>

#include "internal.h"

const char *TIPQP_API(status_str)(tipqp_status s) {
  static const char *const text[TIPQP_STATUS_COUNT] = {
      [TIPQP_OK] = "ok",
      [TIPQP_ERR_NULL_ARG] = "null argument or planner not initialised",
      [TIPQP_ERR_MEM_TOO_SMALL] = "memory block or log buffer too small",
      [TIPQP_ERR_PATTERN_MISMATCH] = "generated CasADi functions do not match robot.h or OSQP's matrices",
      [TIPQP_ERR_NONFINITE_INPUT] = "non-finite input",
      [TIPQP_ERR_EVAL] = "generated function evaluation failed or gave non-finite data",
      [TIPQP_ERR_QP_PRIMAL_INFEASIBLE] = "QP primal infeasible",
      [TIPQP_ERR_QP_DUAL_INFEASIBLE] = "QP dual infeasible",
      [TIPQP_ERR_QP_MAX_ITER] = "QP not solved to tolerance within max_iter",
      [TIPQP_ERR_QP_NONFINITE] = "QP solution not finite",
      [TIPQP_ERR_QP_OTHER] = "QP solver failure",
      [TIPQP_ERR_INPUT_RANGE] = "input out of range",
      [TIPQP_WARN_MARGIN_LOW] = "tip-over margin below threshold (command valid; re-plan)",
      [TIPQP_WARN_TASK_RELAXED] = "task infeasible, solved as a penalty (command valid and safe; task not met)",
      [TIPQP_ERR_ALREADY_INITIALISED] = "another planner of this library is live (release it first)",
      [TIPQP_WARN_TASK_SCALED] =
          "task and TPC could not both hold: task scaled along its path (command valid and safe)",
      [TIPQP_ERR_TIP_UNAVOIDABLE] = "no rate within the bounds keeps u <= 0: command minimises max_j u_j",
  };
  if ((int)s < 0 || (int)s >= TIPQP_STATUS_COUNT) return "unknown status";
  return text[s];
}

#ifndef TIPQP_VERSION
#error "TIPQP_VERSION (the package version) is set by runtime/CMakeLists.txt from pyproject.toml"
#endif
#define TIPQP_STR_(x) #x
#define TIPQP_STR(x) TIPQP_STR_(x)

const char *TIPQP_API(version)(void) {
  return "tipqp " TIPQP_VERSION " abi " TIPQP_STR(TIPQP_ABI_VERSION) " robot " TIPQP_ROBOT_NAME
                                                                     " generated " TIPQP_MANIFEST_HASH;
}

tipqp_status TIPQP_API(abi)(tipqp_abi *out, size_t size) {
  const tipqp_abi a = {
      .abi_version = TIPQP_ABI_VERSION,
      .status_count = TIPQP_STATUS_COUNT,
      .sizeof_abi = sizeof(tipqp_abi),
      .sizeof_dims = sizeof(tipqp_dims),
      .sizeof_step_input = sizeof(tipqp_step_input),
      .sizeof_step_output = sizeof(tipqp_step_output),
      .sizeof_scenario = sizeof(tipqp_scenario),
  };
  if (!out) return TIPQP_ERR_NULL_ARG;
  if (size < sizeof(a.abi_version)) return TIPQP_ERR_MEM_TOO_SMALL;
  memcpy(out, &a, size < sizeof(a) ? size : sizeof(a)); /* an older, shorter tipqp_abi gets its prefix */
  return TIPQP_OK;
}

tipqp_status TIPQP_API(dims)(tipqp_dims *out) {
  if (!out) return TIPQP_ERR_NULL_ARG;
  *out = (tipqp_dims){
      .nq = TIPQP_NQ,
      .nwheel = TIPQP_NWHEEL,
      .ns = TIPQP_NS,
      .nee = TIPQP_NEE,
      .ntask = TIPQP_NTASK,
      .nload = TIPQP_NLOAD,
      .qp_n = TIPQP_QP_N,
      .qp_m = TIPQP_QP_M,
      .p_nnz = TIPQP_P_NNZ,
      .a_nnz = TIPQP_A_NNZ,
      .log_cols = TIPQP_LOG_COLS,
      .dt = TIPQP_DT,
      .robot = TIPQP_ROBOT_NAME,
      .manifest_hash = TIPQP_MANIFEST_HASH,
  };
  return TIPQP_OK;
}

int TIPQP_API(priv_all_finite)(const double *v, size_t n) {
  size_t i;
  for (i = 0; i < n; i++)
    if (!isfinite(v[i])) return 0;
  return 1;
}
