"""Drake systems of the package: ``edmp`` (the learned movement as blocks), ``robot`` (the Panda and its
controllers); ``pose`` converts poses at their ports. The pick-up scenario built from them is ``edmps_drake.pickup``."""
