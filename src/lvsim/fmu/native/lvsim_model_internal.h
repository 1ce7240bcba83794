/* lvsim native FMU: the corner equations shared by the model and the integrator. */
#ifndef LVSIM_MODEL_INTERNAL_H
#define LVSIM_MODEL_INTERNAL_H

#include "lvsim_model.h"

/* Right-hand side of one corner at total height H (local state order LV_C_*); returns 0, 1
 * if the air column H - h2 is not positive, 2 if the rubber height h2 is not positive. */
int lv_corner_rhs(const lv_corner_par *p, double height, const double *y, int valve,
                  double *dydt);

/* Analytic Jacobian d(dy/dt)/dy (5 x 3) and d(dy/dt)/dH of one corner. */
void lv_corner_jacobian(const lv_corner_par *p, double height, const double *y, int valve,
                        double jac[LV_N_CSTATE][LV_N_CDYN], double dfdh[LV_N_CSTATE]);

#endif
