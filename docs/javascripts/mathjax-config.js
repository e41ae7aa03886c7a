// MathJax 3 (vendored in docs/javascripts/mathjax/, Apache-2.0) for pymdownx.arithmatex's generic output:
// \( ... \) inline and \[ ... \] display, only inside the elements arithmatex marks.
window.MathJax = {
  tex: {inlineMath: [["\\(", "\\)"]], displayMath: [["\\[", "\\]"]], processEscapes: true, processEnvironments: true},
  options: {ignoreHtmlClass: ".*|", processHtmlClass: "arithmatex"},
  svg: {fontCache: "global"}
};
