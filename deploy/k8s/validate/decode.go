package main

import (
	"encoding/json"
	"errors"
	"fmt"
	"reflect"
	"regexp"
	"strconv"
	"strings"

	"k8s.io/apimachinery/pkg/runtime"
	"k8s.io/apimachinery/pkg/runtime/schema"
	jsonserializer "k8s.io/apimachinery/pkg/runtime/serializer/json"
	"sigs.k8s.io/yaml"
)

// typeMeta is what every document must say about itself.
type typeMeta struct {
	APIVersion string `json:"apiVersion"`
	Kind       string `json:"kind"`
	Metadata   struct {
		Name string `json:"name"`
	} `json:"metadata"`
}

// decoder decodes documents into the k8s.io/api types their apiVersion and
// kind name, with the API server's own strict decoder (the one behind
// fieldValidation=Strict): YAML duplicate keys, fields the type does not
// have and values of the wrong type are errors.
type decoder struct {
	scheme     *runtime.Scheme
	serializer *jsonserializer.Serializer
}

func newDecoder(scheme *runtime.Scheme) decoder {
	return decoder{scheme: scheme, serializer: jsonserializer.NewSerializerWithOptions(
		jsonserializer.DefaultMetaFactory, scheme, scheme,
		jsonserializer.SerializerOptions{Yaml: true, Strict: true})}
}

var (
	quotedField     = regexp.MustCompile(`(?:unknown|duplicate) field "([^"]+)"`)
	yamlDuplicate   = regexp.MustCompile(`line (\d+): key "([^"]+)" already set in map`)
	notRegisteredRE = regexp.MustCompile(`no kind "([^"]*)" is registered for version "([^"]*)"`)
)

// decode returns the typed object of doc, or the problems that stop it
// from being one (the Problem's File is left for the caller).
func (d decoder) decode(doc document) (runtime.Object, typeMeta, []Problem) {
	at := func(field, message string) Problem {
		return Problem{Document: doc.index, Line: doc.firstLine, Field: field, Message: message}
	}
	var meta typeMeta
	asJSON, err := yaml.YAMLToJSON(doc.text)
	if err != nil {
		return nil, meta, []Problem{at("", "not YAML: "+err.Error())}
	}
	if string(asJSON) == "null" {
		return nil, meta, nil // only comments
	}
	if err := json.Unmarshal(asJSON, &meta); err != nil {
		return nil, meta, []Problem{at("", "not a Kubernetes object (a mapping with apiVersion and kind): "+err.Error())}
	}
	named := func(p Problem) Problem {
		p.Kind, p.Name = meta.Kind, meta.Metadata.Name
		return p
	}
	switch {
	case meta.Kind == "":
		return nil, meta, []Problem{named(at("kind", "Required value"))}
	case meta.APIVersion == "":
		return nil, meta, []Problem{named(at("apiVersion", "Required value"))}
	}

	obj, _, err := d.serializer.Decode(doc.text, nil, nil)
	if err == nil {
		return obj, meta, nil
	}
	if runtime.IsNotRegisteredError(err) {
		message := fmt.Sprintf("unknown kind %q of apiVersion %q (not a type of k8s.io/api's registered groups: %s)",
			meta.Kind, meta.APIVersion, err)
		if m := notRegisteredRE.FindStringSubmatch(err.Error()); m != nil {
			message = fmt.Sprintf("unknown kind %q of apiVersion %q: k8s.io/api has no such type", m[1], m[2])
		}
		return nil, meta, []Problem{named(at("kind", message))}
	}
	if strict, ok := runtime.AsStrictDecodingError(err); ok {
		var problems []Problem
		for _, e := range strict.Errors() {
			problems = append(problems, named(strictProblem(doc, e)))
		}
		return nil, meta, problems
	}
	// A fatal decoding error: a value of the wrong type, a malformed quantity.
	p := named(at("", decodeMessage(err)))
	if typed, typeErr := d.scheme.New(schema.FromAPIVersionAndKind(meta.APIVersion, meta.Kind)); typeErr == nil {
		if field, fieldErr, ok := locateDecodeError(asJSON, reflect.TypeOf(typed)); ok {
			p.Field, p.Message = field, decodeMessage(fieldErr)
		}
	}
	return nil, meta, []Problem{p}
}

// decodeMessage: what is wrong with a value, without encoding/json's Go
// struct names.
func decodeMessage(err error) string {
	var typeErr *json.UnmarshalTypeError
	if errors.As(err, &typeErr) {
		return fmt.Sprintf("cannot be %s (the type is %s)", typeErr.Value, typeErr.Type)
	}
	return strings.TrimPrefix(err.Error(), "json: ")
}

// strictProblem turns one of the strict decoder's findings into a Problem
// with the field it names (and the file line for YAML duplicate keys).
func strictProblem(doc document, err error) Problem {
	p := Problem{Document: doc.index, Line: doc.firstLine, Message: err.Error()}
	if m := quotedField.FindStringSubmatch(err.Error()); m != nil {
		p.Field = m[1]
		p.Message = strings.SplitN(err.Error(), " field", 2)[0] + " field"
		return p
	}
	if m := yamlDuplicate.FindStringSubmatch(err.Error()); m != nil {
		line, _ := strconv.Atoi(m[1])
		p.Line = doc.firstLine + line - 1
		p.Field = m[2]
		p.Message = "duplicate key (YAML keeps only the last; the API server rejects it in strict mode)"
	}
	return p
}
