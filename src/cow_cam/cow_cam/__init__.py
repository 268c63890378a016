"""McConnell-Payne cerebral autoregulation (pure model) and the CAM node."""
