"""How far δ moves under the cycle's timing and the assumed parameters, and its figures."""
