"""
Offline designs (LMIs with cvxpy) and their independent numerical certificates.

Apart from the run-time core, which never imports this package: a design writes a gains
file (``core/gains_file.py``) that a scenario references. ``registry.py`` lists the
designs ``ft-formation design`` runs (``--list``); each design module cites the paper and
theorem it implements.

* :mod:`ft_formation.design.certificate`: re-check of LMI values by their eigenvalues
  (:func:`certify`) and a solver wrapper with fall-back (:func:`solve`);
* :mod:`ft_formation.design.delayed_consensus_hinf`: the delayed-consensus tracker's H-inf
  conditions (Yu et al., Drones 2024, Theorems 1-3), gains ``K_a1, K_a2`` of Eq. (7);
* :mod:`ft_formation.design.output_coupled_ftc_lmi`,
  :mod:`ft_formation.design.output_coupled_ftc_verified`: the output-coupled FTC's printed
  LMIs and our verified route (Liu et al., IEEE TCNS 2018);
* :mod:`ft_formation.design.uio_lmi`: the UIO's gains by the observer block of LMI (15).

"""
