"""The simulation notebook's VR: the end camera, the wireframe overlay of the virtual model at the
target state, the live 3-D viewer, and the machine-vision baseline (mark detection + PnP)."""
