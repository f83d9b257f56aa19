"""The DART plant: two velocity-commanded Gen3 arms, wrist F/T sensors, the box, friction contacts and disturbances."""
