"""The laws: stage 1, stage 2, the supervisor, the observer, currents, actuation, gains."""
