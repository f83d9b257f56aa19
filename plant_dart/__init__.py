"""The DART plant: two velocity-commanded Gen3 arms, F/T sensors, the box, disturbances."""
