"""The vehicle model: parameters, physics laws, state layout, the right-hand
sides of the car and of the four corners, the integrator and the wheel loads.

Nothing here knows about scenarios, measured records or output files.
"""
