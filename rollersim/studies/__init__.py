"""The paper's studies (Zhang et al. 2014, Sections 4.1–4.3), each beside the paper's numbers.

`rollersim.studies.paper.run` (``rollersim paper``) runs them all and writes the figures and a Markdown
report; each study is a function of a `rollersim.studies.common.Context` returning a
`rollersim.studies.common.StudyResult`.
"""

#: The studies in the order they run: (key, "module:function"). Here, in the package's (standard library only)
#: module, so that ``rollersim --help`` lists them without importing the studies.
STUDIES = (
    ("fig7_fig8", "rollersim.studies.design:fig7_fig8"),
    ("fig9_fig10", "rollersim.studies.position:fig9_fig10"),
    ("fig11", "rollersim.studies.performance:fig11"),
    ("fig12_13", "rollersim.studies.wind_conditions:fig12_13"),
    ("table2", "rollersim.studies.rotor_speed:table2"),
    ("fig14", "rollersim.studies.wind_conditions:fig14"),
    ("fig15_table3", "rollersim.studies.turbine16:fig15_table3"),
)
