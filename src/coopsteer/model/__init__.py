"""The plant: steering wheel and arm (Eqs. 1-2), single-track vehicle, straight road."""
