"""Simulated DAQ captures of an encoder on a DC motor: profiles, seeds and the simulator."""
