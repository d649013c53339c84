"""The paper's study: the six cases, Tables 2–4, Figs. 3–8, the calibration of the cycle's timing, the step study."""
