"""Control laws with no solve on board: max L/D and the quasi-equilibrium glides of thesis Ch. 4
(``qeg``) and their drag valley (``valley``), the SQP-trained feedback laws (``trained_law``) and
their training (``law_training``), and offline flights of any of them in energy height
(``offline``)."""
