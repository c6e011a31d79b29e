/* The chain and kinematic functions without the chain parameter check (marv_chain.h and
 * marv_kinematic.h have the checked ones), for the core's own callers whose parameters passed
 * marv_chain_validate() once and cannot change since: the controller's own copy of its
 * configuration (validated by marv_controller_init, never written after it). Given valid
 * parameters, the same results as the public functions; every other argument is checked as
 * there. Private to firmware/src (not in include/). On the M4F the checks were about 490 of
 * the paper node step's 12,358 instructions (4 calls a step). */
#ifndef MARV_CHAIN_TRUSTED_H
#define MARV_CHAIN_TRUSTED_H

#include "marv/marv_chain.h"

int marv_chain_poses_from_tractor_trusted(const marv_chain_params *p, const marv_pose *tractor,
                                          const marv_real gamma[], marv_real alpha,
                                          marv_chain_poses *out);
int marv_chain_vel_backward_trusted(const marv_chain_params *p, const marv_real gamma[],
                                    marv_real uN, marv_real wN, marv_chain_vel *out);
int marv_chain_vel_forward_trusted(const marv_chain_params *p, const marv_real gamma[],
                                   marv_real u0, marv_real w0, marv_chain_vel *out);
int marv_chain_diff_to_wheels_trusted(const marv_chain_params *p, marv_real u0, marv_real w0,
                                      marv_real *v_left, marv_real *v_right);
/* marv_kin_to_tractor (marv_kinematic.h) on trusted chain parameters. */
int marv_kin_to_tractor_trusted(const marv_chain_params *chain, const marv_real gamma[],
                                marv_real u_N_ref, marv_real w_N_ref, marv_real *u0_ref,
                                marv_real *w0_ref, marv_chain_vel *all);

#endif /* MARV_CHAIN_TRUSTED_H */
