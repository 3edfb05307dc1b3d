/*
 * libwake — steady engineering wake model of a wind farm, with an advection-delay layer.
 *
 * C99 interface. The implementation reproduces PyWake 2.6's PropagateDownwind formula for formula
 * (Bastankhah–Porté-Agel / Niayifar Gaussian deficits, squared-sum or linear superposition, Jiménez
 * or GCL Hill-vortex deflection, Crespo–Hernández added turbulence) for one turbine type.
 *
 * Embedded rules: lw_context_create() allocates everything, once, for a maximum farm size; every
 * evaluation call afterwards allocates nothing and takes time bounded by the turbine count. A context
 * is thread-compatible: distinct contexts may be used from distinct threads at once, one context from
 * one thread at a time (it keeps the cached geometry and scratch space of its last call).
 *
 * Conventions (PyWake's): x east, y north [m]; wd meteorological [deg], the direction the wind comes
 * FROM (270 = flow along +x); yaw [deg] is the rotor misalignment relative to the wind, positive
 * counter-clockwise seen from above (at wd 270, +20 deg moves the wake towards -y).
 * Arrays named *_i are per turbine (index = the caller's turbine index); *_ci are row-major
 * [case][turbine]; *_ji are row-major [source j][receiver i].
 */
#ifndef LIBWAKE_LIBWAKE_H
#define LIBWAKE_LIBWAKE_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The library is built with hidden visibility; everything declared here is its public ABI. */
#if defined(__GNUC__)
#pragma GCC visibility push(default)
#endif

#define LW_VERSION_MAJOR 0
#define LW_VERSION_MINOR 2

/* Largest power/thrust table a turbine may have (rows). */
#define LW_MAX_TABLE_ROWS 512
/* Largest number of points in the deflection integration (PyWake's default is 20). */
#define LW_MAX_DEFLECTION_POINTS 64

typedef enum lw_status {
  LW_OK = 0,
  LW_ERR_ARGUMENT = 1,     /* NULL pointer, bad count, bad value in a configuration */
  LW_ERR_CAPACITY = 2,     /* more turbines / table rows than the context was created for */
  LW_ERR_NONFINITE = 3,    /* NaN or Inf in an input */
  LW_ERR_RANGE = 4,        /* finite but out of the model's range (e.g. ws < 0, TI < 0) */
  LW_ERR_UNKNOWN_MODEL = 5,
  LW_ERR_IO = 6,           /* turbine file missing or malformed */
  LW_ERR_NO_MEMORY = 7,
  LW_ERR_NO_LAYOUT = 8     /* evaluation before lw_set_layout() */
} lw_status;

/* A human-readable message for a status code (static storage). */
const char *lw_status_message(lw_status status);

/* ---------------------------------------------------------------------------------------------
 * Model configuration
 * ------------------------------------------------------------------------------------------- */
typedef enum lw_deficit_kind {
  LW_DEFICIT_BASTANKHAH = 0, /* k constant (PyWake default 0.0324555) */
  LW_DEFICIT_NIAYIFAR = 1    /* k = a0 * TI + a1 (Niayifar & Porté-Agel 2016) */
} lw_deficit_kind;

typedef enum lw_superposition_kind {
  LW_SUPERPOSITION_SQUARED_SUM = 0,
  LW_SUPERPOSITION_LINEAR_SUM = 1
} lw_superposition_kind;

typedef enum lw_deflection_kind {
  LW_DEFLECTION_NONE = 0,
  LW_DEFLECTION_JIMENEZ = 1, /* Jiménez et al. 2010, integrated numerically as PyWake does */
  LW_DEFLECTION_GCL_HILL = 2 /* Larsen et al. 2020, Hill's ring-vortex self-induced deflection */
} lw_deflection_kind;

typedef enum lw_turbulence_kind {
  LW_TURBULENCE_NONE = 0,            /* TI_eff = ambient TI */
  LW_TURBULENCE_CRESPO_HERNANDEZ = 1 /* added TI, SqrMaxSum, area-overlap rotor average */
} lw_turbulence_kind;

typedef struct lw_model_config {
  lw_deficit_kind deficit;
  lw_superposition_kind superposition;
  lw_deflection_kind deflection;
  lw_turbulence_kind turbulence;
  double bastankhah_k;          /* wake expansion for LW_DEFICIT_BASTANKHAH [-] */
  double niayifar_a[2];         /* k = a[0] * TI + a[1] for LW_DEFICIT_NIAYIFAR */
  int niayifar_use_effective_ti;/* 1: TI_eff of the source turbine, 0: ambient TI */
  double ceps;                  /* epsilon = ceps * sqrt(beta) [-] */
  double ct_limit;              /* Ct clipped to this in beta [-] */
  double jimenez_beta;          /* Jiménez wake-expansion coefficient [-] */
  int deflection_points;        /* points of the deflection integral (2..LW_MAX_DEFLECTION_POINTS) */
  double crespo_c[4];           /* TI_add = c0 a^c1 TI^c2 (dw/D)^c3 */
} lw_model_config;

/*
 * Named configurations:
 *   "bastankhah-jimenez"      PyWake's defaults (config A): Bastankhah, squared sum, Jiménez, no
 *                             turbulence model — this wake does not depend on TI.
 *   "niayifar-jimenez"        Niayifar (k from ambient TI), squared sum, Jiménez, no added
 *                             turbulence: the MPC's default, so a TI estimate acts on the wake.
 *   "niayifar-jimenez-crespo" config B: Niayifar (k from the source's TI_eff), squared sum,
 *                             Jiménez, Crespo–Hernández.
 *   "bastankhah-hill"         Bastankhah, squared sum, GCL Hill-vortex deflection.
 */
lw_status lw_model_config_by_name(const char *name, lw_model_config *config_out);
/* The names above, NULL-terminated (static storage). */
const char *const *lw_model_config_names(void);
/* Checks every field; LW_OK or LW_ERR_ARGUMENT. */
lw_status lw_model_config_validate(const lw_model_config *config);

/* ---------------------------------------------------------------------------------------------
 * Turbine
 * ------------------------------------------------------------------------------------------- */
typedef struct lw_turbine {
  double diameter_m;
  double hub_height_m;
  int n_rows;                              /* table rows, ws ascending */
  double ws_mps[LW_MAX_TABLE_ROWS];
  double power_w[LW_MAX_TABLE_ROWS];
  double ct[LW_MAX_TABLE_ROWS];
} lw_turbine;

/* DTU 10 MW as PyWake 2.6 tabulates it (incl. its 6 % loss; D 178.3 m, hub 119 m). */
void lw_turbine_dtu10mw(lw_turbine *turbine_out);
/* A turbine from a CSV file shaped like tests/data/dtu10mw_pywake.csv: lines starting with '#'
 * are comments, one header line naming the columns with their units exactly, in any case:
 * ws_mps (or ws_m_s), power_w, ct; a column in another unit (power_kw) is refused, naming it. Then
 * rows of three numbers with ws strictly ascending and ws, power, ct >= 0. */
lw_status lw_turbine_load_csv(const char *path, double diameter_m, double hub_height_m,
                              lw_turbine *turbine_out);
/* The named turbines (NULL-terminated, static storage): "dtu10mw" (above), "v80" (the Vestas V80
 * 2 MW of Horns Rev 1 as PyWake 2.6.20 tabulates it: D 80 m, hub 70 m, linear, end values held). */
const char *const *lw_turbine_names(void);
/* A named turbine; LW_ERR_ARGUMENT for a name not in lw_turbine_names(). */
lw_status lw_turbine_by_name(const char *name, lw_turbine *turbine_out);
/* A turbine as the processes' --turbine and wake-eval's "turbine" give it: a name, or a CSV table
 * (lw_turbine_load_csv's format: header ws_mps,power_w,ct) with its rotor diameter and hub height
 * in metres, "PATH:D=<m>:hub=<m>" (e.g. "my_turbine.csv:D=80:hub=70"). On failure, error (when
 * not NULL, error_size bytes) holds one line; for the table it names the file and the line. */
lw_status lw_turbine_from_spec(const char *spec, lw_turbine *turbine_out, char *error, size_t error_size);
/* Yawed operation (PyWake's SimpleYawModel): P = P_tab(ws cos yaw), Ct = Ct_tab(ws cos yaw) cos^2 yaw,
 * linear interpolation, clamped to the table ends. Either output may be NULL. */
void lw_turbine_power_ct(const lw_turbine *turbine, double ws_mps, double yaw_deg, double *power_w,
                         double *ct);

/* ---------------------------------------------------------------------------------------------
 * Layouts
 * ------------------------------------------------------------------------------------------- */
/* The named layouts (NULL-terminated, static storage): "row3" (the paper's 3 turbines 5 D apart
 * along x), "grid4x4" (16 turbines, 5 D along x, 4 D along y; turbine i at column i % 4, row i / 4),
 * both in rotor diameters diameter_m; "hornsrev1" (the 80 published positions of Horns Rev 1 in
 * metres, min x = min y = 0; meant for the "v80" turbine). */
const char *const *lw_layout_names(void);
/* A named layout into x_m, y_m (capacity values each); LW_ERR_ARGUMENT for an unknown name,
 * LW_ERR_CAPACITY when it has more than capacity turbines. */
lw_status lw_layout_by_name(const char *name, double diameter_m, int capacity, int *n_out, double *x_m,
                            double *y_m);
/* A layout as the processes' --layout takes it: a name above, "x,y;x,y;..." [m], or a CSV file
 * (header x_m,y_m exactly, any case: x_km is refused; then one "x,y" row a turbine, '#' comments) — then checked as lw_layout_validate()
 * does with min_spacing_m = diameter_m. On failure error holds one line (a file's names the line). */
lw_status lw_layout_from_spec(const char *spec, double diameter_m, int capacity, int *n_out, double *x_m,
                              double *y_m, char *error, size_t error_size);
/* 1 .. capacity turbines, finite positions, none at another's position, none closer than
 * min_spacing_m to another (the processes use one rotor diameter). LW_OK, or an error status with
 * one line in error (when not NULL). */
lw_status lw_layout_validate(int n_turbines, const double *x_m, const double *y_m, double min_spacing_m,
                             int capacity, char *error, size_t error_size);

/* ---------------------------------------------------------------------------------------------
 * Farm context
 * ------------------------------------------------------------------------------------------- */
typedef struct lw_context lw_context;

typedef struct lw_inflow {
  double ws_mps; /* free-stream (ambient) wind speed at hub height, >= 0 */
  double wd_deg; /* meteorological wind direction */
  double ti;     /* ambient turbulence intensity, >= 0 (e.g. 0.07) */
} lw_inflow;

/* Per-turbine outputs of a farm evaluation. Any pointer may be NULL (not wanted). */
typedef struct lw_farm_result {
  double *ws_eff_mps; /* effective hub wind speed incl. wakes, before the cos(yaw) projection */
  double *ct;         /* thrust coefficient, yaw-reduced */
  double *ti_eff;     /* effective turbulence intensity */
  double *power_w;    /* electrical power */
} lw_farm_result;

/* Allocates a context for up to max_turbines turbines of one type. NULL on failure (status_out
 * tells why, when not NULL). The turbine and configuration are copied. */
lw_context *lw_context_create(int max_turbines, const lw_turbine *turbine,
                              const lw_model_config *config, lw_status *status_out);
void lw_context_destroy(lw_context *context);
int lw_context_max_turbines(const lw_context *context);
/* Replace the model configuration (no allocation). */
lw_status lw_context_set_config(lw_context *context, const lw_model_config *config);
const lw_turbine *lw_context_turbine(const lw_context *context);

/* Set the layout (n <= max_turbines). Geometry depending on wd is cached per wind direction. */
lw_status lw_set_layout(lw_context *context, int n_turbines, const double *x_m, const double *y_m);
int lw_layout_size(const lw_context *context);
/* Turbines out of service (tripped, stopped): they make no power, no thrust and no wake in every
 * evaluation that follows. out_i: one flag per turbine of the layout (nonzero: out), or NULL: all
 * in service. lw_set_layout() puts every turbine back in service. Set it before
 * lw_delayed_save_prefix(), not between a save and its resumes. */
lw_status lw_set_out_of_service(lw_context *context, const unsigned char *out_i);

/* One flow case. yaw_deg_i may be NULL (all zero). */
lw_status lw_evaluate(lw_context *context, const lw_inflow *inflow, const double *yaw_deg_i,
                      const lw_farm_result *result);

/* Many cases on the current layout: n_cases yaw sets (yaw_deg_ci, row-major [case][turbine]) and
 * either one inflow for all (n_inflows == 1) or one per case (n_inflows == n_cases). Outputs are
 * row-major [case][turbine]; any may be NULL. */
lw_status lw_evaluate_batch(lw_context *context, int n_cases, const lw_inflow *inflows,
                            int n_inflows, const double *yaw_deg_ci, double *ws_eff_mps_ci,
                            double *ct_ci, double *ti_eff_ci, double *power_w_ci);

/* Hub-height wind speed at n_points arbitrary points (x_m, y_m) for one flow case, as PyWake's flow
 * map (every turbine's wake from the solved farm, same superposition). */
lw_status lw_flow_field(lw_context *context, const lw_inflow *inflow, const double *yaw_deg_i,
                        int n_points, const double *x_m, const double *y_m, double *ws_mps_out);

/* ---------------------------------------------------------------------------------------------
 * Advection delay (paper, "Delay modeling")
 * ------------------------------------------------------------------------------------------- */
/* Delay_ji = ((x_i - x_j) cos(theta) + (y_i - y_j) sin(theta)) / U, theta = 270 - wd the flow
 * direction; zero where j is not upstream of i (and on the diagonal). delay_s_ji [s] and
 * delay_steps_ji = round(delay / dt_s) to nearest; either output may be NULL. */
lw_status lw_delay_matrix(const lw_context *context, double ws_mps, double wd_deg, double dt_s,
                          double *delay_s_ji, int *delay_steps_ji);

/* Power of every turbine i at step k of a yaw trajectory when each upstream turbine j acts with its
 * yaw at step k - d_ji (the wake it shed d_ji steps earlier). yaw_deg_ki is row-major
 * [step][turbine] over n_steps steps; indices before 0 are held at step 0 (the oldest known yaw).
 * Each receiver is evaluated with its own delayed yaw vector (one propagation per receiver, stopped
 * at the receiver). */
lw_status lw_evaluate_delayed(lw_context *context, const lw_inflow *inflow,
                              const double *yaw_deg_ki, int n_steps, int k,
                              const int *delay_steps_ji, double *power_w_i);

/* The same for one receiver only (one propagation, stopped at it): the MPC's inner loop. */
lw_status lw_evaluate_delayed_turbine(lw_context *context, const lw_inflow *inflow,
                                      const double *yaw_deg_ki, int n_steps, int k,
                                      const int *delay_steps_ji, int receiver, double *power_w);
/* Resumable single-receiver evaluation (for optimisers that vary a few yaws and hold the rest).
 * A receiver's propagation runs over the positions of the downwind order (lw_downwind_order) up to
 * its own. lw_delayed_save_prefix() runs the first n_sources of them (positions 0 .. n_sources - 1,
 * 0 <= n_sources <= the receiver's position) with the delayed yaws of step k and saves what they
 * leave for the rest into the caller's buffer `state` of lw_delayed_state_size() doubles;
 * lw_delayed_resume_turbine() restores it and runs the remaining positions with the yaws of
 * yaw_deg_ki at step k, returning the receiver's power. The result is lw_evaluate_delayed_turbine's,
 * bit for bit, whenever the yaws the first n_sources positions see at that step (their delayed rows)
 * are those they saw when the state was saved; the step k and the trajectory may differ otherwise.
 * The state belongs to the context's layout and configuration, the inflow (ws, wd, TI) and the
 * receiver it was saved for; a resume with any of them changed is refused (LW_ERR_ARGUMENT). The
 * state is plain memory owned by the caller (copy, keep, discard freely); neither call allocates,
 * and both use the context's scratch space like the other evaluation calls. */
/* Doubles of one saved state: fixed for a context (2 max_turbines + a small header). */
size_t lw_delayed_state_size(const lw_context *context);
lw_status lw_delayed_save_prefix(lw_context *context, const lw_inflow *inflow,
                                 const double *yaw_deg_ki, int n_steps, int k,
                                 const int *delay_steps_ji, int receiver, int n_sources,
                                 double *state);
lw_status lw_delayed_resume_turbine(lw_context *context, const lw_inflow *inflow,
                                    const double *yaw_deg_ki, int n_steps, int k,
                                    const int *delay_steps_ji, int receiver, const double *state,
                                    double *power_w);

/* Subset evaluation for large farms: a receiver's propagation over chosen positions of
 * the downwind order only. fixed_pos (ascending, before the receiver's position) are the sources
 * that hold between resumes; varying_pos (ascending, the receiver's own position last) those whose
 * yaws may differ. lw_delayed_save_subset() propagates the fixed sources among the fixed and varying
 * positions (every other position left out: no power, no wake) and saves the varying positions'
 * accumulators into state; lw_delayed_resume_subset() restores them, propagates the varying
 * sources among the varying positions with the yaws of step k and returns the receiver's power.
 * The varying sources' wakes on the fixed ones are left out: the caller (lw_wake_reach's reach sets)
 * vouches that they cannot reach them, nor the left-out positions the receiver. With every position
 * before a split in fixed_pos and the rest in varying_pos this is lw_delayed_save_prefix /
 * lw_delayed_resume_turbine bit for bit; otherwise the sums run in another order (round-off). The
 * reach_ji (n x n, [source][receiver] by turbine, as lw_wake_reach fills it; NULL: every pair)
 * leaves out the wakes of the pairs it marks 0 as well. The state (lw_delayed_state_size() doubles)
 * belongs to the inflow, the receiver and the varying list it was saved with; neither call
 * allocates. LW_ERR_ARGUMENT for lists that break these rules. */
lw_status lw_delayed_save_subset(lw_context *context, const lw_inflow *inflow, const double *yaw_deg_ki,
                                 int n_steps, int k, const int *delay_steps_ji, int receiver,
                                 const int *fixed_pos, int n_fixed, const int *varying_pos, int n_varying,
                                 const unsigned char *reach_ji, double *state);
lw_status lw_delayed_resume_subset(lw_context *context, const lw_inflow *inflow, const double *yaw_deg_ki,
                                   int n_steps, int k, const int *delay_steps_ji, int receiver,
                                   const int *varying_pos, int n_varying, const unsigned char *reach_ji,
                                   const double *state, double *power_w);

/* Direct wake reach at one inflow: reach_ji[j * n + i] = 1 where turbine j's wake may change the
 * inflow of turbine i by more than rel_tolerance * ws [m/s] (i later in the downwind order), for
 * any yaw of j with |yaw| <= yaw_bound_deg and any thrust its table allows; 0 where it cannot. A
 * bound, not the wake: the Gaussian's width at the largest expansion and initial width the model
 * allows at this inflow, plus the largest Jiménez deflection. With the GCL Hill deflection every
 * later turbine counts. Chains (j's wake changes t, t's changes i) are the caller's to follow. */
lw_status lw_wake_reach(lw_context *context, const lw_inflow *inflow, double yaw_bound_deg,
                        double rel_tolerance, unsigned char *reach_ji);

/* Downwind order of the layout for a wind direction: order_out[p] = turbine at position p
 * (upstream first), as the evaluation uses it. */
lw_status lw_downwind_order(lw_context *context, double wd_deg, int *order_out);

/* Fixed-capacity ring buffer of applied yaw (one row of n_turbines values per step). */
typedef struct lw_yaw_history lw_yaw_history;
lw_yaw_history *lw_yaw_history_create(int n_turbines, int capacity_steps);
void lw_yaw_history_destroy(lw_yaw_history *history);
void lw_yaw_history_clear(lw_yaw_history *history);
/* Append one step; the oldest step is dropped when full. */
lw_status lw_yaw_history_push(lw_yaw_history *history, const double *yaw_deg_i);
int lw_yaw_history_size(const lw_yaw_history *history);
/* Yaw of turbine i `steps_ago` steps before the newest (0 = newest); beyond the oldest entry the
 * oldest is held. Returns 0 when the history is empty. */
double lw_yaw_history_get(const lw_yaw_history *history, int turbine, int steps_ago);
/* Copy the newest n_steps rows, oldest first, into out_ki ([step][turbine]); rows older than the
 * history hold its oldest row. LW_ERR_ARGUMENT when the history is empty. */
lw_status lw_yaw_history_copy_recent(const lw_yaw_history *history, int n_steps, double *out_ki);

#if defined(__GNUC__)
#pragma GCC visibility pop
#endif

#ifdef __cplusplus
}
#endif

#endif /* LIBWAKE_LIBWAKE_H */
