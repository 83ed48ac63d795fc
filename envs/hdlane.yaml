# Conda environment for every hdlane rule (snakemake --use-conda / --sdm conda).
# Versions match constraints-cpu.txt; tests/test_envs.py keeps them in sync.
# The hdlane package itself is installed from the repository root (two levels up).
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python =3.11
  - pip
  - defusedxml =0.7.1
  - jsonschema =4.26.0
  - matplotlib =3.11.2
  - numpy =2.2.6
  - opencv-python-headless =4.12.0.88
  - pandas =3.1.2
  - pyarrow =26.0.1
  - pytorch =2.13.0
  - pyproj =3.7.2
  - pyyaml =6.0.4
  - scipy =1.17.1
  - shapely =2.2.0
  - pip:
      - -e ../
