"""taspl_sim: the iiwa 7 R800 in MuJoCo with the thesis' two tasks, and the sim and tracker nodes."""
