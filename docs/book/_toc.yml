# Table of contents of the course site (see _config.yml). Every notebook in notebooks/ is a chapter, in file
# order (01_..., 02_...), so a new notebook appears without editing this file.
format: jb-book
root: intro
parts:
  - caption: The course
    chapters:
      - glob: notebooks/*
  - caption: Reference
    chapters:
      - file: map
      - file: model
      - file: walking_nmpc
      - file: state_estimation
