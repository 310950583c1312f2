"""The paper's studies (Zhang et al. 2014, Sections 4.1–4.3), each beside the paper's numbers.

`rollersim.studies.paper.run` (``rollersim paper``) runs them all and writes the figures and a Markdown
report; each study is a function of a `rollersim.studies.common.Context` returning a
`rollersim.studies.common.StudyResult`.
"""
