"""The vehicle model: parameters, physics laws, state layout, the right-hand
sides of the car and of the four corners, the integrator and the wheel loads.

Nothing here knows about scenarios, measured records or output files.

- Vehicle data: :mod:`~lvsim.model.params` (:class:`~lvsim.model.params.Vehicle`),
  :mod:`~lvsim.model.vehicle_parts` (its sections), :mod:`~lvsim.model.rods`.
- Physics laws shared by both models: :mod:`lvsim.model.physics`.
- The car: :mod:`~lvsim.model.layout` (state and input layouts and their
  labels), :mod:`~lvsim.model.car_parameters` (parameter vector, static
  state), :mod:`~lvsim.model.geometry`, :mod:`~lvsim.model.car` (right-hand
  side, frame loads), :mod:`~lvsim.model.drive_table` (inputs at a time),
  :mod:`~lvsim.model.linalg` (stage equations), :mod:`~lvsim.model.wheel_loads`.
- The four corners (the FMU's engine): :mod:`~lvsim.model.corner` (Python API),
  :mod:`~lvsim.model.corner_model` (equations and layout),
  :mod:`~lvsim.model.corner_parameters`, :mod:`~lvsim.model.corner_advance`.
- The integrator: :mod:`~lvsim.model.integrator` (entry points),
  :mod:`~lvsim.model.integrator_kernel` (step loop),
  :mod:`~lvsim.model.integrator_models` (the two models behind one interface),
  :mod:`~lvsim.model.rodas5p`, :mod:`~lvsim.model.valve_logic`,
  :mod:`~lvsim.model.status_codes`.
"""
