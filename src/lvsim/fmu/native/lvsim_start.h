/* lvsim native FMU: start values of the parameters and the GUID of the model description.
 *
 * lvsim.fmu.native_build.build_native_fmu writes this file for the vehicle and rods the FMU
 * is built for (into the FMU's sources/ and for its binaries). This copy holds the built-in
 * vehicle `default` with nominal rods, for building the sources and the test driver alone.
 * Order: LVSIM_VEHICLE_PARAMETERS of lvsim_params.h.
 */
#ifndef LVSIM_START_H
#define LVSIM_START_H

#include "lvsim_params.h"

#define LVSIM_GUID "{lvsim-native-default-0000}"
#define LVSIM_VERSION "0.2.0"

static const double LVSIM_START_VEHICLE[LVSIM_N_VEHICLE] = {
    0.2, 0.2, 2000000.0, 20000.0, 0.05, 0.04, 0.0001, 670000.0, 780000.0, 101325.0,
    293.15, 287.05, 1.4, 1e-05, 0.15, 1.91, 3.0, 2e-06, 2e-06};
static const double LVSIM_START_RTOL = 1e-06;
static const double LVSIM_START_MAX_STEP = 1.0;
static const double LVSIM_START_ROD[4] = {0.0, 0.0, 0.0, 0.0};
static const double LVSIM_START_LOAD[4] = {53323.659375, 53323.659375, 53323.659375,
                                           53323.659375};

#endif
