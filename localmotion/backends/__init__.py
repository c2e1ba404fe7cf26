"""Backends layer: the built-in simulators' adapters (kinematic, SUMO, highway-env).

The interface they implement lives in `localmotion.interfaces`.
"""
