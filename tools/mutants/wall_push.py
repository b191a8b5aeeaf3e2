# Mutants of diagrams/studies/wall_push.py (WallPush's prediction and its error).
CATALOGUE = [
    M("studies/wall_push.py", "return self.stick_N if self.friction > 0 else self.slide_N", "return self.stick_N if self.friction >= 0 else self.slide_N", "frictionless wall predicted as sticking"),
    M("studies/wall_push.py", "return self.stick_N if self.friction > 0 else self.slide_N", "return self.slide_N if self.friction > 0 else self.stick_N", "stick and slide swapped"),
    M("studies/wall_push.py", "return abs(self.simulated_N - self.predicted_N) / self.predicted_N", "return abs(self.simulated_N - self.predicted_N) / self.simulated_N", "error relative to the simulated force"),
    M("studies/wall_push.py", '            "predicted_N": self.predicted_N,', '            "predicted_N": self.stick_N,', "dict reports the stick force as the prediction"),
    M("studies/wall_push.py", '            "slide_series_N": self.slide_series_N,', '            "slide_series_N": self.slide_N,', "dict reports the wrong slide force"),
    M("studies/wall_push.py", "        start = np.asarray(point, float) + approach_m * n", "        start = np.asarray(point, float) - approach_m * n", "start behind the wall"),
]
