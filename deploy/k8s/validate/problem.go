package main

import "fmt"

// Problem is one thing wrong with one document of one manifest file.
type Problem struct {
	File     string // base name inside the checked directory
	Document int    // 1-based index among the file's documents ("---" separated)
	Line     int    // line of the file where the document (or the fault, when known) is
	Kind     string // the document's kind and name, when they could be read
	Name     string
	Field    string // JSON path inside the document, e.g. spec.template.spec.containers[0].image
	Message  string
}

func (p Problem) String() string {
	where := fmt.Sprintf("%s: document %d (line %d", p.File, p.Document, p.Line)
	if p.Kind != "" {
		where += ", " + p.Kind
		if p.Name != "" {
			where += " " + p.Name
		}
	}
	where += ")"
	if p.Field != "" {
		return fmt.Sprintf("%s: %s: %s", where, p.Field, p.Message)
	}
	return fmt.Sprintf("%s: %s", where, p.Message)
}
